"""Side-by-side speed of gym-pusht (PyPI) and pusht-sim on the same two workloads.

Workloads (the same as `pusht_sim::workload` and the criterion bench `benches/sim.rs`):
  near: target = agent position + N(0, 20^2) per coordinate (mostly free motion)
  push: target = block origin  + N(0, 30^2) per coordinate (the agent keeps pushing the block)
Episodes start from diffusion_policy's legacy reset of seeds 0, 1, 2, ... (numpy RandomState,
set through gym-pusht's reset_to_state) and reset every 300 steps; coverage is computed every step
(it is part of gym-pusht's step). The noise is numpy RandomState(0).randn(), the same stream as
the Rust workload.

Run it with any Python that has gym-pusht, e.g. a virtual environment of your choice:

    python3 -m venv .venv-gym && .venv-gym/bin/pip install gym-pusht
    PYTHON=.venv-gym/bin/python                     # or python3
    $PYTHON scripts/gym_pusht_bench.py              # gym-pusht only
    $PYTHON scripts/gym_pusht_bench.py --compare    # + pusht-sim, ratios

Not part of `cargo test`. Timings are single-process wall clock and process CPU time; run on an
otherwise idle machine and repeat (--repeat) to take the median.
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

EPISODE = 300
ROOT = pathlib.Path(__file__).resolve().parent.parent


def legacy_state(seed):
    rs = np.random.RandomState(seed)
    return [float(rs.randint(50, 450)), float(rs.randint(50, 450)), float(rs.randint(100, 400)),
            float(rs.randint(100, 400)), rs.randn() * 2 * np.pi - np.pi]


def run_gym(kind, steps, gym_make):
    if gym_make:
        import gymnasium as gym
        import gym_pusht  # noqa: F401  (registers gym_pusht/PushT-v0)
        env = gym.make("gym_pusht/PushT-v0", obs_type="state", max_episode_steps=10**9)
    else:
        from gym_pusht.envs.pusht import PushTEnv
        env = PushTEnv(obs_type="state")
    rs = np.random.RandomState(0)
    seed = 0
    obs, _ = env.reset(options={"reset_to_state": legacy_state(seed)})
    sd, base = (20.0, slice(0, 2)) if kind == "near" else (30.0, slice(2, 4))
    cov = 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(steps):
        b = obs[base]
        action = np.array([b[0] + sd * rs.randn(), b[1] + sd * rs.randn()])
        obs, _, _, _, info = env.step(action)
        cov += info["coverage"]
        if (k + 1) % EPISODE == 0:
            seed += 1
            obs, _ = env.reset(options={"reset_to_state": legacy_state(seed)})
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"impl": "gym-pusht", "workload": kind, "steps": steps, "steps_per_s": steps / wall,
            "steps_per_cpu_s": steps / cpu, "coverage_sum": cov}


def run_rust(steps):
    cmd = ["cargo", "run", "--release", "-q", "-p", "pusht-sim", "--example", "throughput", "--", str(steps)]
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20000, help="env steps per workload (default 20000)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions; the median is reported (default 3)")
    ap.add_argument("--gym-make", action="store_true", help="use gym.make (wrappers) instead of PushTEnv")
    ap.add_argument("--compare", action="store_true", help="also run pusht-sim's throughput example")
    args = ap.parse_args()

    gym = {}
    for kind in ("near", "push"):
        runs = [run_gym(kind, args.steps, args.gym_make) for _ in range(args.repeat)]
        for r in runs:
            print(json.dumps(r))
        gym[kind] = statistics.median(r["steps_per_s"] for r in runs)
    if not args.compare:
        return
    rust = {}
    for _ in range(args.repeat):
        for r in run_rust(max(args.steps * 10, 200000)):
            print(json.dumps(r))
            rust.setdefault((r["engine"], r["workload"]), []).append(r["steps_per_s"])
    print("\n| workload | gym-pusht steps/s | pusht-sim engine | pusht-sim steps/s | ratio |")
    print("|---|---|---|---|---|")
    for (engine, kind), v in sorted(rust.items()):
        med = statistics.median(v)
        print(f"| {kind} | {gym[kind]:,.0f} | {engine} | {med:,.0f} | {med / gym[kind]:.1f}x |")


if __name__ == "__main__":
    sys.exit(main())
