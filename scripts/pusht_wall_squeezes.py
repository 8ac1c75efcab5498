"""gym-pusht rollouts that squeeze the T into the walls, for pusht-sim's wall-contact fidelity test.

Writes crates/pusht-sim/tests/data/wall_squeezes.json (read by crates/pusht-sim/tests/wall_squeezes.rs):

* each of the four walls, the T pressed by the tip of its stem and by the flat of its bar: placed
  25-30 px from the wall with the agent behind it, every action 8 px from the agent towards the T's
  centre of gravity, so the agent follows the T and keeps pushing it into the wall for the ~100
  steps after the first contact;
* the four corners, the T driven in diagonally in the same way (stem first, bar corner first), where
  its corners pass the end of the neighbouring wall's segment;
* noisy-policy-like pushing: closed loop, 15 px from the agent towards the block's centre of gravity
  plus the official BID noise (``docs/reference/bid-official.md`` §8: per dimension
  s = (U[0,1) + 0.5)·(±1), redrawn every 5 steps, offset eta·s·(Q1 − Q0) with the policy's predicted
  15 px displacement, eta = 1.5), from legacy starts that reach a wall;
* two closed-loop probes of the issue that first showed the difference (legacy seed 1005 pushed
  through its centre; legacy seed 2012 with targets jumping N(0, 30^2) around the block).

Actions are rounded to 1e-6 px before gym-pusht steps them, so the stored actions are the exact
inputs; states are stored rounded to 1e-9 px / rad (the replay test's tolerance is 1e-3 px). For
every rollout the script also replays gym-pusht against itself with each action moved by 1e-7 px
and prints the largest state difference: the fixtures are chosen where gym-pusht itself is not
sensitive at that scale.

    python3 -m venv .venv-gym && .venv-gym/bin/pip install gym-pusht==0.1.8
    .venv-gym/bin/python scripts/pusht_wall_squeezes.py           # rewrite the file
    .venv-gym/bin/python scripts/pusht_wall_squeezes.py --check   # compare with the committed file

Made with gym-pusht 0.1.8, pymunk 6.11.1 (Chipmunk 7.0.3), numpy 2.4.6, Python 3.11.
"""

import argparse
import json
import math
import pathlib
import sys

import numpy as np
import pymunk
from gym_pusht.envs.pusht import PushTEnv

OUT = pathlib.Path(__file__).resolve().parent.parent / "crates/pusht-sim/tests/data/wall_squeezes.json"
STEPS = 120
NOISY_STEPS = 150
LO, HI = 7.0, 504.0  # the walls' inner faces
COG = np.array([0.0, 45.0])  # the block's centre of gravity in its local frame


def legacy_state(seed):
    """diffusion_policy's legacy start: numpy RandomState(seed) draws, in this order."""
    rs = np.random.RandomState(seed)
    return [float(rs.randint(50, 450)), float(rs.randint(50, 450)), float(rs.randint(100, 400)),
            float(rs.randint(100, 400)), float(rs.randn() * 2 * np.pi - np.pi)]


def cog(env):
    return np.array(env.block.local_to_world(tuple(COG)))


def placed(centre, direction, angle, lead, offset):
    """The start with the T's centre of gravity at `centre` and angle `angle`, the agent `lead` px
    behind it along `direction` (a unit vector towards the wall), shifted sideways by `offset` px."""
    d = np.array(direction, dtype=np.float64)
    agent = np.array(centre) - lead * d + offset * np.array([-d[1], d[0]])
    # reset_to_state's legacy order puts the centre of gravity at state[2:4] + (0, 45).
    return [float(agent[0]), float(agent[1]), float(centre[0]), float(centre[1] - 45.0), float(angle)]


def aim(speed):
    """Closed loop: every action `speed` px from the agent towards the T's centre of gravity, so the
    agent follows the T and keeps pressing it into the wall once it is there."""
    def policy(env):
        a = np.array(env.agent.position)
        d = cog(env) - a
        return a + speed * d / max(np.linalg.norm(d), 1e-12)
    return policy


def noisy_push(rng, eta=1.5, period=5):
    """The closed-loop policy with the official noise's 5-step offsets (stateful)."""
    state = {"k": 0, "offset": np.zeros(2)}

    def policy(env):
        a = np.array(env.agent.position)
        d = cog(env) - a
        u = d / max(np.linalg.norm(d), 1e-12)
        q0, q1 = a + 15.0 * u, a + 30.0 * u  # the predicted chunk's first two targets
        if state["k"] % period == 0:
            s = (rng.uniform(0, 1, 2) + 0.5) * rng.choice([-1.0, 1.0], 2)
            state["offset"] = eta * s * (q1 - q0)
        state["k"] += 1
        return q0 + state["offset"]

    return policy


def centre_push(rng):
    def policy(env):
        a = np.array(env.agent.position)
        d = cog(env) - a
        return a + 15.0 * d / (np.linalg.norm(d) + 1e-12) + rng.normal(0, 3, 2)
    return policy


def jump_block(rng):
    return lambda env: np.array(env.block.position) + rng.normal(0, 30, 2)


def depth_past_walls(env):
    """How far the T's outline reaches past the walls' inner faces (px, 0 if inside)."""
    verts = [env.block.local_to_world(v) for s in env._block_shapes for v in s.get_vertices()]
    return max(0.0, max(max(LO - v.x, v.x - HI, LO - v.y, v.y - HI) for v in verts))


def run(init, actions=None, policy=None, steps=STEPS, nudge=0.0):
    """One rollout; returns the (rounded) actions it stepped, the states and contact counts, how
    far the T was past the walls after each step and how many steps had a wall contact whose
    normal is not the wall's (a T corner past the end of a wall's segment, or EPA's direction)."""
    env = PushTEnv(obs_type="state")
    obs0, _ = env.reset(options={"reset_to_state": init})
    tilted = [False]

    def post_solve(arbiter, space, data):
        env._handle_collision(arbiter, space, data)
        if any(isinstance(sh, pymunk.Segment) for sh in arbiter.shapes):
            n = arbiter.contact_point_set.normal
            tilted[0] |= min(abs(n.x), abs(n.y)) > 1e-6

    env.collision_handeler.post_solve = post_solve
    acts, out, depths, off_axis = [], [], [], 0
    for k in range(steps):
        tilted[0] = False
        a = actions[k] if actions is not None else [round(float(x), 6) for x in policy(env)]
        acts.append(a)
        obs, *_ = env.step(np.array(a, dtype=np.float64) + nudge)
        out.append({"state": [float(x) for x in obs], "n_contacts_raw": int(env.n_contact_points)})
        depths.append(depth_past_walls(env))
        off_axis += tilted[0]
    return [float(x) for x in obs0], acts, out, depths, off_axis


def record(name, init, actions=None, policy=None, steps=STEPS):
    obs0, acts, out, depths, off_axis = run(init, actions, policy, steps)
    deepest, past = max(depths), sum(d > 2.0 for d in depths)
    _, _, nudged, _, _ = run(init, acts, steps=steps, nudge=1e-7)
    self_diff = max(max(abs(p - q) for p, q in zip(s["state"][:4], t["state"][:4])) for s, t in zip(out, nudged))
    for s in out:
        s["state"] = [round(x, 9) for x in s["state"]]
    print(f"  {name:24s} {steps} steps, T up to {deepest:5.1f} px past a wall ({past:3d} steps > 2 px, {off_axis:3d} off-axis), "
          f"gym-pusht vs itself +1e-7 px: {self_diff:.1e} px")
    return {"name": name, "init": init, "init_state": obs0, "actions": acts, "steps": out,
            "depth_px": round(deepest, 3), "steps_past_2px": past, "off_axis_steps": off_axis, "self_nudge_px": float(f"{self_diff:.2e}")}


def reaches_wall(seed, policy, steps):
    _, _, _, depths, _ = run(legacy_state(seed), policy=policy, steps=steps)
    return max(depths) > 2.0


def rollouts():
    pi = math.pi
    out = []
    # Walls: (name, wall direction, the T angle whose stem points at the wall).
    walls = [("left", (-1.0, 0.0), pi / 2), ("top", (0.0, -1.0), pi), ("right", (1.0, 0.0), -pi / 2),
             ("bottom", (0.0, 1.0), 0.0)]
    for name, d, stem_angle in walls:
        d = np.array(d)
        # Stem first: the stem tip (75 px from the centre of gravity) 30 px from the face.
        centre = np.array([256.0, 256.0]) + d * (248.5 - 75.0 - 30.0)
        out.append(record(f"wall_{name}_stem", placed(centre, d, stem_angle + 0.05, 65.0, 3.0), policy=aim(8.0)))
        # Bar first: the bar's outer face (45 px from the centre of gravity) 25 px from the face.
        centre = np.array([256.0, 256.0]) + d * (248.5 - 45.0 - 25.0)
        out.append(record(f"wall_{name}_bar", placed(centre, d, stem_angle + pi - 0.08, 95.0, -8.0),
                          policy=aim(8.0)))
    # Corners: a T corner (bar corner or stem-tip corner) driven diagonally into each world corner,
    # the push through the centre of gravity and that vertex, the T turned by `tilt` off that line.
    # (Tilts picked, among +-0.02 to 0.05, where the corner reaches past a wall's end.)
    corners = [("top_left", (-1.0, -1.0), (-60.0, 0.0), 0.02), ("top_right", (1.0, -1.0), (15.0, 120.0), 0.05),
               ("bottom_right", (1.0, 1.0), (60.0, 0.0), 0.03), ("bottom_left", (-1.0, 1.0), (-15.0, 120.0), -0.05)]
    local = [np.array(v) for sh in ([(-60, 0), (60, 0), (60, 30), (-60, 30)], [(-15, 30), (15, 30), (15, 120), (-15, 120)])
             for v in sh]
    for name, c, vertex, tilt in corners:
        d = np.array(c) / math.sqrt(2.0)
        corner = np.array([LO if c[0] < 0 else HI, LO if c[1] < 0 else HI])
        arm = np.array(vertex) - COG
        angle = math.atan2(d[1], d[0]) - math.atan2(arm[1], arm[0]) + tilt
        r = lambda v: np.array([math.cos(angle) * v[0] - math.sin(angle) * v[1],
                                math.sin(angle) * v[0] + math.cos(angle) * v[1]])
        centre = corner - d * (np.linalg.norm(arm) + 15.0)
        behind = max(float(np.dot(r(v - COG), -d)) for v in local)
        out.append(record(f"corner_{name}", placed(centre, d, angle, behind + 20.0, 0.0), policy=aim(7.0)))
    # Noisy-policy-like pushing from legacy starts that reach a wall.
    found = 0
    for seed in range(5000, 5100):
        if found == 4:
            break
        if reaches_wall(seed, noisy_push(np.random.default_rng(seed)), NOISY_STEPS):
            out.append(record(f"noisy_push_{seed}", legacy_state(seed),
                              policy=noisy_push(np.random.default_rng(seed)), steps=NOISY_STEPS))
            found += 1
    # The probes that first showed the difference.
    out.append(record("centre_push_1005", legacy_state(1005), policy=centre_push(np.random.default_rng(1005)),
                      steps=100))
    out.append(record("jump_block_2012", legacy_state(2012), policy=jump_block(np.random.default_rng(2012)),
                      steps=60))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="compare with the committed file, exit 1 on a difference")
    args = ap.parse_args()
    doc = {
        "note": "gym-pusht 0.1.8 (pymunk 6.11.1) wall squeezes made by scripts/pusht_wall_squeezes.py. "
                "'steps[k]' is the state after actions[k] (rounded to 1e-9); 'n_contacts_raw' is "
                "PushTEnv.n_contact_points; 'depth_px' how far the T reached past a wall's inner face and 'steps_past_2px' on how many steps "
                "it was more than 2 px past (the polygon across the wall's centre line); 'off_axis_steps' on how "
                "many steps a wall contact's normal was not the wall's; "
                "'self_nudge_px' gym-pusht's own largest state change with every action moved by 1e-7 px.",
        "rollouts": rollouts(),
    }
    if args.check:
        old = json.loads(OUT.read_text())
        worst = 0.0
        for a, b in zip(old["rollouts"], doc["rollouts"], strict=True):
            assert a["name"] == b["name"] and a["actions"] == b["actions"], a["name"]
            for s, t in zip(a["steps"], b["steps"], strict=True):
                worst = max(worst, max(abs(p - q) for p, q in zip(s["state"], t["state"])))
        print(f"largest difference from {OUT.name}: {worst:.1e}")
        sys.exit(0 if worst <= 1e-9 else 1)
    OUT.write_text(json.dumps(doc, separators=(",", ":")))
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
