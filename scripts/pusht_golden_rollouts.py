"""Regenerates (or checks) the gym-pusht reference data read by the pusht-sim tests.

Two files in crates/pusht-sim/tests/data/:

* golden_rollouts.json: 6 rollouts x 300 scripted actions from the diffusion_policy test starts
  (seeds 100000..100005, legacy set order). The actions are this file's inputs (scripted pushes,
  kept as they were first recorded); every recorded quantity after them is regenerated here by
  replaying them in gym-pusht.
* dp_eval_inits.json: the 56 diffusion_policy evaluation starts (train seeds 0..5, test seeds
  100000..100049), drawn with numpy's legacy RandomState sampler and placed with the legacy set
  order plus one settle substep, exactly as diffusion_policy's PushTEnv does.

Needs gym-pusht 0.1.8 (pymunk 6.11.1, numpy 2.x) in the interpreter that runs it; the Rust tests do
not. In a virtual environment of your choice:

    python3 -m venv .venv-gym && .venv-gym/bin/pip install gym-pusht==0.1.8
    .venv-gym/bin/python scripts/pusht_golden_rollouts.py           # check: exit 1 past 1e-12
    .venv-gym/bin/python scripts/pusht_golden_rollouts.py --write   # rewrite both files
"""

import argparse
import json
import pathlib
import sys

import numpy as np
from gym_pusht.envs.pusht import PushTEnv

DATA = pathlib.Path(__file__).resolve().parent.parent / "crates/pusht-sim/tests/data"
GOLDEN = DATA / "golden_rollouts.json"
INITS = DATA / "dp_eval_inits.json"
TOLERANCE = 1e-12

GOLDEN_NOTE = (
    "Reference rollouts produced by the gym-pusht 0.1.8 PushT environment (pymunk 6.11.1; identical with "
    "pymunk 6.2.1 as pinned by diffusion_policy). 'init' is passed as reset_to_state (legacy order: position "
    "then angle, so the block rotates about its centre of gravity), followed by one settle substep as gym-pusht "
    "does; the actions are scripted pushes. Each step records the 5-number state [agent_x, agent_y, block_x, "
    "block_y, block_angle mod 2pi], coverage, reward, success and terminated after the 10 physics substeps of "
    "that action."
)
INITS_NOTE = (
    "Diffusion Policy eval initial states (legacy RandomState sampler, legacy set order). train seeds 0..5, "
    "test seeds 100000..100049 (pusht_lowdim.yaml / pusht_image.yaml: n_train=6, n_test=50, "
    "test_start_seed=100000, legacy_test=True, max_steps=300). 'sampled' = raw [ax, ay, bx, by, angle] drawn "
    "from np.random.RandomState(seed); 'obs' = first observation [ax, ay, bx, by, angle mod 2pi] after "
    "_set_state (position then angle) + one 0.01 s space.step."
)


def floats(xs):
    return [float(x) for x in xs]


def replay(rollout):
    """Replays one golden rollout's actions and records what the Rust tests compare against."""
    env = PushTEnv(obs_type="state")
    obs0, _ = env.reset(options={"reset_to_state": rollout["init"]})
    result = {
        "init_state": floats(obs0),
        "order": "legacy",
        "init_angle_raw": float(env.block.angle),
        "init_block_vel": floats(env.block.velocity),
        "init_block_angvel": float(env.block.angular_velocity),
        "steps": [],
    }
    for a in rollout["actions"]:
        obs, reward, terminated, _, info = env.step(np.array(a, dtype=np.float64))
        result["steps"].append({
            "state": floats(obs),
            "coverage": float(info["coverage"]),
            "reward": float(reward),
            "success": bool(info["is_success"]),
            "terminated": bool(terminated),
            "angle_raw": float(env.block.angle),
            "agent_vel": floats(env.agent.velocity),
            "block_vel": floats(env.block.velocity),
            "block_angvel": float(env.block.angular_velocity),
            "keypoints": floats(PushTEnv.get_keypoints(env._block_shapes).flatten()),
            "n_contacts_raw": int(env.n_contact_points),
        })
    return dict(rollout, result=result)


def dp_start(seed):
    """diffusion_policy's legacy reset: RandomState(seed) draw, position-then-angle set, one settle step."""
    rs = np.random.RandomState(seed=seed)
    sampled = [
        rs.randint(50, 450), rs.randint(50, 450),
        rs.randint(100, 400), rs.randint(100, 400),
        rs.randn() * 2 * np.pi - np.pi,
    ]
    env = PushTEnv(obs_type="state")
    obs, _ = env.reset(options={"reset_to_state": sampled})
    return {"seed": seed, "sampled": floats(sampled), "obs": floats(obs)}


def max_diff(a, b, path=""):
    """Largest absolute difference between two JSON trees of the same shape (inf where they differ in shape)."""
    if isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys():
        return max((max_diff(a[k], b[k], f"{path}.{k}") for k in a), default=(0.0, path))
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return max((max_diff(x, y, f"{path}[{i}]") for i, (x, y) in enumerate(zip(a, b))), default=(0.0, path))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and type(a) is type(b):
        return (abs(a - b), path)
    return (0.0, path) if a == b else (float("inf"), path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite the files instead of checking them")
    args = ap.parse_args()

    old_golden = json.loads(GOLDEN.read_text())
    golden = {"note": GOLDEN_NOTE, "rollouts": [replay(r) for r in old_golden["rollouts"]]}
    inits = {
        "note": INITS_NOTE,
        "train": [dp_start(s) for s in range(6)],
        "test": [dp_start(s) for s in range(100000, 100050)],
    }
    if args.write:
        GOLDEN.write_text(json.dumps(golden))
        INITS.write_text(json.dumps(inits, indent=1))
        print(f"wrote {GOLDEN} and {INITS}")
        return 0
    # Coverage goes through shapely's polygon intersection, whose last bit varies between builds.
    bad = 0
    for path, new in ((GOLDEN, golden), (INITS, inits)):
        diff, where = max_diff(json.loads(path.read_text()), new)
        ok = diff <= TOLERANCE
        print(f"{path.name}: {'matches' if ok else 'DIFFERS'} (largest difference {diff:.3g} at {where or '-'})")
        bad += not ok
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
