"""Shared fixtures: the repository root and the `xtask` binary for the CLI parity test."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def xtask():
    """Path of the `xtask` binary: $TVBID_XTASK, else built with `cargo build --release -p xtask`."""
    path = os.environ.get("TVBID_XTASK")
    if path:
        return path
    if shutil.which("cargo") is None or not (ROOT / "xtask").is_dir():
        pytest.skip("TVBID_XTASK is unset and cargo or the repository's xtask/ is not available")
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "xtask"], cwd=ROOT, check=True)
    return str(ROOT / "target" / "release" / "xtask")
