"""Side by side with gym-pusht (PyPI): same observations to 1e-6 px, and a printed steps/s table.

Both environments are reset with the same seed (our default sampler makes gym-pusht 0.1.8's draw from
the same gymnasium generator, so this also checks the starts) and receive the same actions: random ones
from the action space, and pushing ones (a 15 px step from the agent towards the block's centre of
gravity plus N(0, 3^2) noise, computed from gym-pusht's state), 10 episodes of 20 steps of each.

Why 20-step episodes: the engines differ by rounding (~1e-8 px per contact step, ~3e-8 rad in the
angle, which the T's 120 px lever arm turns into a few 1e-6 px on the vertices: the vertex
observation is held to 1e-5 px), and rounding differences grow over long contact-rich episodes.
Long episodes, including the agent squeezing the T into a wall, are checked by
``test_fidelity.py`` (50 closed-loop episodes of 300 steps, each within 1 px of gym-pusht) and by
the vendored wall-squeeze rollouts of ``crates/pusht-sim/tests/wall_squeezes.rs``.
``test_long_horizon_table`` prints both engines side by side.
"""

import os
import time

import numpy as np
import pytest

import tvbid

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
gym_pusht = pytest.importorskip("gym_pusht.envs.pusht", reason="gym-pusht is not installed (pip install gym-pusht)")

TOL_PX = 1e-6


def _flat(obs):
    if isinstance(obs, dict):
        return np.concatenate([obs["environment_state"], obs["agent_pos"]])
    return np.asarray(obs, dtype=np.float64)


def _action(kind, ref, rng):
    if kind == "random":
        return ref.action_space.sample()
    agent = np.array(ref.agent.position)
    d = np.array(ref.block.local_to_world((0, 45))) - agent
    n = np.linalg.norm(d)
    return agent + d / max(n, 1e-12) * min(n, 15.0) + rng.normal(0, 3, 2)


def _diff(obs_type, a, b):
    d = np.abs(_flat(a) - _flat(b))
    if obs_type == "state":
        d[4] = min(d[4], 2 * np.pi - d[4])  # the angle mod 2 pi may wrap on opposite sides of 0
    return d.max()


def _side_by_side(obs_type, seed, steps, kind, other=None, nudge=0.0, tol=TOL_PX):
    """Max |obs difference| per step between gym-pusht and `other` (default: our env)."""
    ref = gym_pusht.PushTEnv(obs_type=obs_type)
    ours = other if other is not None else tvbid.PushTEnv(obs_type=obs_type)
    o_ref, _ = ref.reset(seed=seed)
    o_ours, _ = ours.reset(seed=seed)
    errs = [_diff(obs_type, o_ref, o_ours)]
    ref.action_space.seed(seed)
    rng = np.random.default_rng(seed)
    contacts = 0
    for _ in range(steps):
        a = _action(kind, ref, rng)
        o_ref, r_ref, t_ref, _, i_ref = ref.step(a)
        o_ours, r_ours, t_ours, _, i_ours = ours.step(np.asarray(a, dtype=np.float64) + nudge)
        errs.append(_diff(obs_type, o_ref, o_ours))
        contacts += ref.n_contact_points > 0
        if other is None and errs[-1] < tol:
            assert t_ref == t_ours and i_ref["is_success"] == i_ours["is_success"]
            assert abs(i_ref["coverage"] - i_ours["coverage"]) < 1e-6 and abs(r_ref - r_ours) < 1e-6
            assert i_ref["n_contacts"] == i_ours["n_contacts"]
    return np.array(errs), contacts


@pytest.mark.parametrize(
    "obs_type, kind, seeds, tol",
    [
        ("state", "random", range(0, 10), TOL_PX),
        ("state", "push", range(10, 20), TOL_PX),
        ("environment_state_agent_pos", "random", range(20, 23), 1e-5),
        ("environment_state_agent_pos", "push", range(23, 26), 1e-5),
    ],
)
def test_same_observations_as_gym_pusht(obs_type, kind, seeds, tol, capsys):
    runs = [_side_by_side(obs_type, s, 20, kind, tol=tol) for s in seeds]
    worst = max(e.max() for e, _ in runs)
    contacts = sum(c for _, c in runs)
    with capsys.disabled():
        print(
            f"\n  gym-pusht vs tvbid, {obs_type}, {kind}: {len(runs)} episodes x 20 steps "
            f"({contacts} steps with contact), max |obs diff| = {worst:.2e} px"
        )
    assert worst < tol


def test_long_horizon_table(capsys):
    """Printed, not asserted: 100-step episodes, ours vs gym-pusht and gym-pusht vs itself nudged by 1e-7 px."""
    rows = []
    for kind in ("random", "push"):
        ours = [_side_by_side("state", s, 100, kind)[0] for s in range(5)]
        nudged = [_side_by_side("state", s, 100, kind, gym_pusht.PushTEnv(obs_type="state"), 1e-7)[0] for s in range(5)]
        for name, errs in (("tvbid", ours), ("gym-pusht + 1e-7 px", nudged)):
            e = np.maximum.accumulate(np.stack(errs), axis=1)
            rows.append(f"  | {kind} | {name} | {e[:, 20].max():.1e} | {e[:, 50].max():.1e} | {e[:, 100].max():.1e} |")
    with capsys.disabled():
        print("\n  max |obs diff| from gym-pusht (px), 5 episodes each, by step")
        print("  | actions | other env | step 20 | step 50 | step 100 |")
        print("  |---|---|---|---|---|")
        print("\n".join(rows))


def _rate(step, n_calls, per_call=1):
    t = time.perf_counter()
    for k in range(n_calls):
        step(k)
    return n_calls * per_call / (time.perf_counter() - t)


def test_steps_per_second_table(capsys):
    """Printed, not asserted: gym-pusht vs our env vs our vector env (64 envs, one thread)."""
    rng = np.random.default_rng(0)
    acts = rng.uniform(0, 512, (300, 64, 2)).astype(np.float32)
    ref = gym_pusht.PushTEnv(obs_type="state")
    ref.reset(seed=0)
    ours = tvbid.PushTEnv(obs_type="state")
    ours.reset(seed=0)
    venv = tvbid.PushTVecEnv(64, obs_type="state", threads=1)
    venv.reset(seed=0)
    rows = []
    for _ in range(2):  # interleaved repetitions: the machine may be shared
        rows.append(
            (
                _rate(lambda k: ref.step(acts[k % 300, 0]), 1500),
                _rate(lambda k: ours.step(acts[k % 300, 0]), 15000),
                _rate(lambda k: venv.step(acts[k % 300]), 600, per_call=64),
            )
        )
    g, s, v = (max(r[i] for r in rows) for i in range(3))
    with capsys.disabled():
        print("\n  env steps/s, random actions (best of 2 interleaved runs, one thread)")
        print("  | env | steps/s | vs gym-pusht |")
        print("  |---|---|---|")
        print(f"  | gym-pusht PushTEnv | {g:,.0f} | 1.0x |")
        print(f"  | tvbid.PushTEnv | {s:,.0f} | {s / g:.1f}x |")
        print(f"  | tvbid.PushTVecEnv(64) | {v:,.0f} | {v / g:.1f}x |")
