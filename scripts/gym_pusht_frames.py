"""Reference frames from gym-pusht for the renderer test of pusht-sim.

Writes crates/pusht-sim/tests/data/render_reference/: `frames.json` (provenance and, per case, the
exact pymunk state: agent position, block position and raw angle, last action), `obs96.png` (the
96 x 96 `pixels` observations of the cases, left to right) and `render680.png` (the 680 x 680
`render()` frames, with the action cross, of the cases marked `render`, left to right). The cases:
fresh resets, pushing steps (agent-block contact marks, several of them antialiased), the block
squeezed into a wall and into a corner (wall contact marks, outlines past the canvas edge), the agent
over a wall, and action crosses clipped at the frame's edge. Read by
crates/pusht-sim/tests/render_reference.rs.

Run it with any Python that has gym-pusht, e.g. a virtual environment of your choice:

    python3 -m venv .venv-gym && .venv-gym/bin/pip install gym-pusht
    PYTHON=.venv-gym/bin/python                     # or python3
    $PYTHON scripts/gym_pusht_frames.py
"""

import importlib.metadata as md
import json
import os
import pathlib

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from gym_pusht.envs.pusht import PushTEnv  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parent.parent / "crates/pusht-sim/tests/data/render_reference"


def record(env, name, render=False):
    a = env._last_action
    return {
        "name": name,
        "agent": [float(v) for v in env.agent.position],
        "block": [float(env.block.position[0]), float(env.block.position[1]), float(env.block.angle)],
        "action": None if a is None else [float(a[0]), float(a[1])],
        "render": render,
        "contacts": int(env.n_contact_points),
        "obs": env._render(visualize=False),
        "frame": env.render() if render else None,
    }


def push_towards(env, target, steps):
    for _ in range(steps):
        env.step(np.array(target, dtype=np.float64))


def cases():
    env = PushTEnv(obs_type="state")
    out = []
    for seed in range(4):
        env.reset(seed=seed)
        out.append(record(env, f"reset seed {seed}", render=seed == 0))
    # Pushing through the block's centre of gravity: contact marks every step.
    env.reset(seed=11)
    rng = np.random.default_rng(0)
    kept, last = 0, -10
    for t in range(60):
        agent = np.array(env.agent.position)
        d = np.array(env.block.local_to_world((0, 45))) - agent
        n = np.linalg.norm(d)
        env.step(agent + d / max(n, 1e-12) * min(n, 15.0) + rng.normal(0, 3, 2))
        if env.n_contact_points > 0 and kept < 4 and t - last >= 4:
            out.append(record(env, f"push seed 11 step {t + 1}", render=kept == 0))
            kept, last = kept + 1, t
    # The agent touching the bar's corner diagonally (antialiased mark).
    env.reset(options={"reset_to_state": [186.0, 290.0, 256.0, 300.0, 0.0]})
    env.step(np.array([189.0, 293.0]))
    out.append(record(env, "diagonal corner contact"))
    # The block squeezed into the left wall, then into the top-left corner.
    env.reset(options={"reset_to_state": [240.0, 250.0, 100.0, 250.0, -np.pi / 2]})
    push_towards(env, [0.0, 250.0], 14)
    out.append(record(env, "squeezed into the left wall"))
    env.reset(options={"reset_to_state": [150.0, 150.0, 80.0, 80.0, 3 * np.pi / 4]})
    push_towards(env, [0.0, 0.0], 15)
    out.append(record(env, "squeezed into the top-left corner", render=True))
    # The agent over a wall (the kinematic agent passes through walls; walls are drawn on top).
    env.reset(options={"reset_to_state": [9.0, 300.0, 300.0, 300.0, 0.4]})
    out.append(record(env, "agent over the left wall"))
    env.reset(options={"reset_to_state": [505.0, 507.0, 300.0, 200.0, 2.0]})
    env.step(np.array([511.0, 511.0]))
    out.append(record(env, "agent in the bottom-right corner, cross at the edge", render=True))
    return out


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    cs = cases()
    obs = np.concatenate([c["obs"] for c in cs], axis=1)
    frames = np.concatenate([c["frame"] for c in cs if c["render"]], axis=1)
    for name, img in (("obs96.png", obs), ("render680.png", frames)):
        cv2.imwrite(str(OUT / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    versions = {p: md.version(p) for p in ("gym-pusht", "pymunk", "pygame", "opencv-python", "numpy")}
    meta = {
        "provenance": {
            "command": "python scripts/gym_pusht_frames.py",
            "versions": versions,
            "what": "gym-pusht PushTEnv: obs96.png = _render(visualize=False) (the pixels observation), "
            "render680.png = render() with the last action's cross; states are pymunk's agent.position, "
            "block.position, block.angle and _last_action after the case's reset/steps",
        },
        "cases": [{k: c[k] for k in ("name", "agent", "block", "action", "render", "contacts")} for c in cs],
    }
    (OUT / "frames.json").write_text(json.dumps(meta, indent=1) + "\n")
    print(f"wrote {len(cs)} cases ({sum(c['render'] for c in cs)} render frames) to {OUT}")


if __name__ == "__main__":
    main()
