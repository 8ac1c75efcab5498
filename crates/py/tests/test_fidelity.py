"""Whole-episode fidelity: closed-loop gym-pusht episodes replayed action for action in tvbid.PushTEnv.

50 episodes of 300 steps from diffusion_policy's legacy starts (seeds 7000-7049, in no fixture), the
actions computed closed loop in gym-pusht 0.1.8 from its own state:

* ``push`` (25 episodes): 15 px from the agent towards the T's centre of gravity plus N(0, 3^2) px,
  which drives the T into walls and corners and keeps pressing it there;
* ``walk`` (25 episodes): a random-walk target, each step moved 20 % of the way to the T's centre of
  gravity plus N(0, 25^2) px.

The same actions are replayed in ``tvbid.PushTEnv`` and, as the reference for what is achievable, in
gym-pusht itself with every action moved by N(0, (1e-7)^2) px: a push through the centre of gravity is
an unstable equilibrium, so some long episodes part even there. An episode "stays within 1 px" if the
T's outline (the largest distance between corresponding vertices) and the agent stay within 1 px of
gym-pusht's for all 300 steps. The test prints both shares and asserts ours is at least gym-pusht's
own share minus 2 points.
"""

import os

import numpy as np
import pytest

import tvbid

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
gym_pusht = pytest.importorskip("gym_pusht.envs.pusht", reason="gym-pusht is not installed (pip install gym-pusht)")

SEEDS = range(7000, 7050)
STEPS = 300
NUDGE_PX = 1e-7
COG = (0.0, 45.0)
# The T's outline vertices in its local frame (bar, then stem).
OUTLINE = np.array([(-60, 0), (60, 0), (60, 30), (-60, 30), (-15, 30), (15, 30), (15, 120), (-15, 120)], float)


def legacy_state(seed):
    """diffusion_policy's legacy start: numpy RandomState(seed) draws, in this order."""
    rs = np.random.RandomState(seed)
    return [float(rs.randint(50, 450)), float(rs.randint(50, 450)), float(rs.randint(100, 400)),
            float(rs.randint(100, 400)), float(rs.randn() * 2 * np.pi - np.pi)]


def kind_of(seed):
    return "push" if seed % 2 == 0 else "walk"


def gym_episode(seed):
    """Closed loop in gym-pusht: the actions and, after each, the state [ax, ay, bx, by, raw angle]."""
    env = gym_pusht.PushTEnv(obs_type="state")
    env.reset(options={"reset_to_state": legacy_state(seed)})
    rng = np.random.default_rng(seed)
    target = np.array(env.agent.position)
    actions, states = [], []
    for _ in range(STEPS):
        agent, cog = np.array(env.agent.position), np.array(env.block.local_to_world(COG))
        if kind_of(seed) == "push":
            d = cog - agent
            a = agent + 15.0 * d / (np.linalg.norm(d) + 1e-12) + rng.normal(0, 3, 2)
        else:
            target = target + 0.2 * (cog - target) + rng.normal(0, 25, 2)
            a = target
        env.step(a)
        actions.append(a)
        states.append([*env.agent.position, *env.block.position, env.block.angle])
    return np.array(actions), np.array(states)


def outline_px(s, g):
    """Largest distance between the agents and between corresponding T vertices of two states."""
    def world(x):
        c, si = np.cos(x[4]), np.sin(x[4])
        return OUTLINE @ np.array([[c, si], [-si, c]]) + x[2:4]
    return max(np.hypot(*(s[:2] - g[:2])), np.hypot(*(world(s) - world(g)).T).max())


def depth_px(states):
    """How far the T's outline reached past the walls' inner faces (7 and 504) in an episode."""
    def world(x):
        c, si = np.cos(x[4]), np.sin(x[4])
        return OUTLINE @ np.array([[c, si], [-si, c]]) + x[2:4]
    return max(max(0.0, 7.0 - w.min(), w.max() - 504.0) for w in map(world, states))


def replay_ours(seed, actions):
    env = tvbid.PushTEnv(obs_type="state")
    env.reset(options={"reset_to_state": legacy_state(seed)})
    return np.array([env.step(a)[0] for a in actions])


def replay_gym(seed, actions):
    env = gym_pusht.PushTEnv(obs_type="state")
    env.reset(options={"reset_to_state": legacy_state(seed)})
    rng = np.random.default_rng(10_000 + seed)
    out = []
    for a in actions:
        env.step(a + rng.normal(0, NUDGE_PX, 2))
        out.append([*env.agent.position, *env.block.position, env.block.angle])
    return np.array(out)


def test_whole_episodes_stay_with_gym_pusht(capsys):
    rows = []
    for seed in SEEDS:
        actions, ref = gym_episode(seed)
        ours = max(outline_px(s, g) for s, g in zip(replay_ours(seed, actions), ref))
        nudged = max(outline_px(s, g) for s, g in zip(replay_gym(seed, actions), ref))
        rows.append((kind_of(seed), ours, nudged, depth_px(ref)))
    lines = []
    for kind in ("push", "walk", "all"):
        sel = [r for r in rows if kind in ("all", r[0])]
        share = [np.mean([r[i] <= 1.0 for r in sel]) for i in (1, 2)]
        walls = sum(r[3] > 2.0 for r in sel)
        lines.append(f"  | {kind} | {len(sel)} ({walls} with the T > 2 px into a wall) | {share[0]:.0%} | {share[1]:.0%} | "
                     f"{np.median([r[1] for r in sel]):.1e} | {np.median([r[2] for r in sel]):.1e} |")
    with capsys.disabled():
        print(f"\n  episodes within 1 px of gym-pusht for all {STEPS} steps (legacy starts {SEEDS[0]}-{SEEDS[-1]})")
        print("  | actions | episodes | tvbid | gym-pusht + 1e-7 px | tvbid median max px | gym-pusht median max px |")
        print("  |---|---|---|---|---|---|")
        print("\n".join(lines))
    ours_share = np.mean([r[1] <= 1.0 for r in rows])
    gym_share = np.mean([r[2] <= 1.0 for r in rows])
    assert ours_share >= gym_share - 0.02, (ours_share, gym_share)
