"""Reference rollouts from gym-pusht for contact cases the golden rollouts do not cover.

Writes crates/pusht-sim/tests/data/reference_rollouts.json: walls (squeeze, corner, slide), an agent
that starts inside the block, the concave corner between bar and stem, the exact (angle-first) set
order, and closed-loop random pushing. Each rollout records the initial state, the actions, and after
every action the 5-number state, the raw block angle and pymunk's raw contact-point count.

Run it with any Python that has gym-pusht, e.g. a virtual environment of your choice:

    python3 -m venv .venv-gym && .venv-gym/bin/pip install gym-pusht
    PYTHON=.venv-gym/bin/python                     # or python3
    $PYTHON scripts/pusht_reference_rollouts.py

Made with gym-pusht 0.1.8, pymunk 6.11.1 (Chipmunk 7.0.3), numpy 2.4.6.
"""

import json
import math
import pathlib

import numpy as np
from gym_pusht.envs.pusht import PushTEnv

STEPS = 120
OUT = pathlib.Path(__file__).resolve().parent.parent / "crates/pusht-sim/tests/data/reference_rollouts.json"


def path(start, waypoints, speed):
    """Targets moving from `start` through `waypoints` at `speed` px per action, then holding."""
    out, p = [], np.array(start, dtype=np.float64)
    for w in waypoints:
        w = np.array(w, dtype=np.float64)
        while np.linalg.norm(w - p) > 1e-9:
            d = w - p
            n = np.linalg.norm(d)
            p = p + d * min(1.0, speed / n)
            out.append(p.copy())
    while len(out) < STEPS:
        out.append(p.copy())
    return out[:STEPS]


def reset(env, init, order):
    if order == "legacy":
        env.reset(options={"reset_to_state": init})
    else:
        # diffusion_policy's legacy=False: angle first, then position, then one settle step.
        env.reset(options={"reset_to_state": init})
        env._setup()
        env.agent.position = list(init[:2])
        env.block.angle = init[4]
        env.block.position = list(init[2:4])
        env.space.step(env.dt)
    return env.get_obs()


def record(name, init, actions, order="legacy", policy=None):
    env = PushTEnv(obs_type="state")
    obs0 = reset(env, init, order)
    steps, acts = [], []
    rs = np.random.RandomState(7)
    for k in range(STEPS):
        if policy is not None:
            s = env.get_obs()
            a = [float(s[2] + 30.0 * rs.randn()), float(s[3] + 30.0 * rs.randn())]
        else:
            a = [float(actions[k][0]), float(actions[k][1])]
        acts.append(a)
        obs, _, _, _, _ = env.step(np.array(a, dtype=np.float64))
        steps.append({
            "state": [float(x) for x in obs],
            "angle_raw": float(env.block.angle),
            "n_contacts_raw": int(env.n_contact_points),
        })
    return {"name": name, "init": init, "order": order, "init_state": [float(x) for x in obs0],
            "actions": acts, "steps": steps}


def main():
    rollouts = [
        # Block pushed sideways into the left wall and squeezed there.
        record("wall_squeeze_left", [240.0, 262.0, 110.0, 250.0, 0.2],
               path([240.0, 262.0], [[190.0, 262.0], [-30.0, 262.0]], 8.0)),
        # Block driven diagonally into the top-left corner.
        record("corner_top_left", [330.0, 330.0, 150.0, 150.0, math.pi / 4],
               path([330.0, 330.0], [[250.0, 250.0], [20.0, 20.0]], 7.0)),
        # Block pushed up against the top wall, then the agent slides along it.
        record("wall_slide_top", [256.0, 240.0, 256.0, 60.0, 0.05],
               path([256.0, 240.0], [[256.0, 150.0], [256.0, 120.0], [120.0, 110.0]], 6.0)),
        # The agent starts inside the bar: the settle step pushes the block out.
        record("agent_inside_block", [250.0, 312.0, 256.0, 300.0, 0.1],
               path([250.0, 312.0], [[250.0, 360.0], [300.0, 380.0]], 5.0)),
        # The agent pushes into the concave corner between the bar and the stem.
        record("concave_corner", [200.0, 280.0, 256.0, 200.0, 0.0],
               path([200.0, 280.0], [[222.0, 252.0], [260.0, 200.0]], 4.0)),
        # Exact set order (angle first), then a push.
        record("exact_order", [300.0, 380.0, 260.0, 240.0, 2.5],
               path([300.0, 380.0], [[260.0, 330.0], [200.0, 250.0]], 6.0), order="exact"),
        # Closed-loop random pushing (target = block origin + N(0, 30^2)), numpy RandomState(7).
        record("random_push", [120.0, 400.0, 200.0, 320.0, -1.0], None, policy="push"),
    ]
    doc = {
        "note": "gym-pusht 0.1.8 (pymunk 6.11.1) rollouts made by scripts/pusht_reference_rollouts.py. "
                "'steps[k]' is the state after actions[k]; 'n_contacts_raw' is PushTEnv.n_contact_points "
                "(contact points of solved arbiters summed over the 10 substeps).",
        "rollouts": rollouts,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(doc, separators=(",", ":")))
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
