"""The README's example runs and prints one line per episode."""

import pathlib
import subprocess
import sys

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "tv_bid_loop.py"


def test_readme_example_runs():
    out = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True, check=True).stdout
    lines = out.splitlines()
    assert len(lines) == 3 and all(line.startswith(f"episode {i}:") for i, line in enumerate(lines))
    assert all("mean sigma" in line for line in lines)
