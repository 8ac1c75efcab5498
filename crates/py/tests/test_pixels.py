"""Pixel observations: gym-pusht's spaces and images (`pixels`, `pixels_agent_pos`, `render()`), the
vector env's batched frames, fidelity against gym-pusht from PyPI, and a printed steps/s table.

Fidelity: gym-pusht and tvbid are driven through the same states (the same reset seeds; pushing
episodes of 20 steps with the same actions, where the two engines agree to 1e-6 px) and their 96 x 96
observations and 680 x 680 `render()` frames are compared pixel by pixel. Both draw the same thing: the
512 x 512 pygame canvas (pygame's polygon, thick-line and disk rasterisers, pymunk's antialiased
contact marks) resized by OpenCV's fixed-point bilinear `cv2.resize`, which `pusht-sim` reproduces
bit for bit; the residual is what the states leave: a vertex within ~1e-6 px of a pixel-rounding
boundary (`round()` of a coordinate ending in .5) or an agent within ~1e-6 px of touching the block
(a contact mark drawn in one and not the other).
"""

import os
import statistics
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tvbid

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

PIXEL_TYPES = ("pixels", "pixels_agent_pos")


@pytest.mark.parametrize("obs_type", PIXEL_TYPES)
def test_pixel_spaces_like_gym_pusht(obs_type):
    env = gym.make("tvbid/PushT-v0", obs_type=obs_type)
    check_env(env.unwrapped, skip_render_check=False)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    pixels = obs if obs_type == "pixels" else obs["pixels"]
    assert pixels.shape == (96, 96, 3) and pixels.dtype == np.uint8
    if obs_type == "pixels_agent_pos":
        assert set(obs) == {"pixels", "agent_pos"} and obs["agent_pos"].dtype == np.float64
        np.testing.assert_array_equal(obs["agent_pos"], env.unwrapped._core.agent_pos())
    # Any observation size, as gym-pusht's observation_width / observation_height.
    small = tvbid.PushTEnv(obs_type=obs_type, observation_width=84, observation_height=60)
    o, _ = small.reset(seed=0)
    assert (o if obs_type == "pixels" else o["pixels"]).shape == (60, 84, 3)
    assert small.observation_space.contains(o)


def test_render_sizes_and_marker():
    env = tvbid.PushTEnv(obs_type="pixels", visualization_width=200, visualization_height=150)
    env.reset(seed=1)
    env.step([300.0, 100.0])
    frame = env.render()
    assert frame.shape == (150, 200, 3)
    assert (frame == [255, 0, 0]).all(axis=2).any()  # the action cross
    assert tvbid.PushTEnv(render_size=120).render().shape == (120, 120, 3)


def test_vector_pixels_match_single_envs_and_threads():
    n, steps = 5, 12
    rng = np.random.default_rng(3)
    actions = rng.uniform(0, 512, (steps, n, 2))
    singles = [tvbid.PushTEnv(obs_type="pixels_agent_pos") for _ in range(n)]
    want = [np.stack([e.reset(seed=20 + i)[0]["pixels"] for i, e in enumerate(singles)])]
    for a in actions:
        want.append(np.stack([e.step(a[i])[0]["pixels"] for i, e in enumerate(singles)]))
    for threads in (1, 2):
        venv = tvbid.PushTVecEnv(n, obs_type="pixels_agent_pos", threads=threads, max_episode_steps=10**6)
        obs, _ = venv.reset(seed=20)
        got = [obs["pixels"]]
        assert obs["pixels"].shape == (n, 96, 96, 3) and obs["pixels"].dtype == np.uint8
        assert obs["agent_pos"].shape == (n, 2)
        for a in actions:
            obs, *_ = venv.step(a)
            assert venv.observation_space.contains(obs)
            got.append(obs["pixels"])
        np.testing.assert_array_equal(np.stack(got), np.stack(want))


def test_vector_pixels_autoreset_frame():
    venv = tvbid.PushTVecEnv(2, obs_type="pixels", max_episode_steps=2)
    obs, _ = venv.reset(seed=7)
    for _ in range(3):  # two steps, then the autoreset step
        obs, reward, *_ = venv.step(np.full((2, 2), 256.0))
    single = tvbid.PushTEnv(obs_type="pixels")
    single.reset(seed=7)
    second, _ = single.reset()
    assert (reward == 0).all()
    np.testing.assert_array_equal(obs[0], second)


# ---- against gym-pusht ---------------------------------------------------------------------------

try:
    import gym_pusht.envs.pusht as gym_pusht
except ImportError:  # the tests above do not need it
    gym_pusht = None
needs_gym_pusht = pytest.mark.skipif(gym_pusht is None, reason="gym-pusht is not installed (pip install gym-pusht)")


def _push(ref, rng):
    agent = np.array(ref.agent.position)
    d = np.array(ref.block.local_to_world((0, 45))) - agent
    n = np.linalg.norm(d)
    return agent + d / max(n, 1e-12) * min(n, 15.0) + rng.normal(0, 3, 2)


def _state_pairs(n_resets, n_episodes, steps):
    """(gym-pusht env, tvbid env) at the same states: fresh resets, then pushing episodes."""
    ref = gym_pusht.PushTEnv(obs_type="pixels_agent_pos")
    ours = tvbid.PushTEnv(obs_type="pixels_agent_pos")
    for seed in range(n_resets):
        yield ref.reset(seed=seed)[0], ours.reset(seed=seed)[0], ref, ours
    for e in range(n_episodes):
        rng = np.random.default_rng(500 + e)
        o_ref, _ = ref.reset(seed=500 + e)
        o_ours, _ = ours.reset(seed=500 + e)
        for _ in range(steps):
            a = _push(ref, rng)
            o_ref = ref.step(a)[0]
            o_ours = ours.step(a)[0]
            yield o_ref, o_ours, ref, ours


def _stats(diffs):
    d = np.stack(diffs).astype(np.int16)
    per_pixel = d.max(axis=-1)
    return {
        "mean": d.mean(),
        "off16": (per_pixel > 16).mean() * 100,
        "identical": int((per_pixel.reshape(len(diffs), -1).max(axis=1) == 0).sum()),
        "frames": len(diffs),
    }


@needs_gym_pusht
def test_pixels_match_gym_pusht(capsys):
    obs_d, frame_d, contact_frames = [], [], 0
    for o_ref, o_ours, ref, ours in _state_pairs(n_resets=120, n_episodes=5, steps=20):
        # Same state (to the engines' 1e-6 px), so the frames can be compared.
        assert np.abs(o_ref["agent_pos"] - o_ours["agent_pos"]).max() < 1e-6
        obs_d.append(np.abs(o_ref["pixels"].astype(np.int16) - o_ours["pixels"]))
        frame_d.append(np.abs(ref.render().astype(np.int16) - ours.render()))
        contact_frames += ref.n_contact_points > 0
    s96, s680 = _stats(obs_d), _stats(frame_d)
    with capsys.disabled():
        print(f"\n  tvbid vs gym-pusht pixels, {s96['frames']} states (120 resets, 5 x 20 pushing steps, {contact_frames} with contact)")
        print("  | image | mean abs diff (of 255) | pixels off by > 16 | identical frames |")
        print("  |---|---|---|---|")
        for name, s in (("obs 96 x 96", s96), ("render() 680 x 680", s680)):
            print(f"  | {name} | {s['mean']:.4f} | {s['off16']:.4f} % | {s['identical']} / {s['frames']} |")
    assert s96["frames"] >= 200
    # The bar (96 x 96), held at 680 x 680 too.
    for s in (s96, s680):
        assert s["mean"] <= 2.0 and s["off16"] <= 2.0


# ---- speed ---------------------------------------------------------------------------------------


def _rate(step, n_calls, per_call=1):
    t = time.perf_counter()
    for k in range(n_calls):
        step(k)
    return n_calls * per_call / (time.perf_counter() - t)


@needs_gym_pusht
def test_pixel_steps_per_second_table(capsys):
    """Printed, not asserted: steps/s with state and pixel observations, and render() at 680, one
    thread, all in one run; repetitions interleaved (the machine may be shared), medians reported.
    TVBID_SPEED_REPEATS sets the repetitions (default 3)."""
    reps = int(os.environ.get("TVBID_SPEED_REPEATS", "3"))
    acts = np.random.default_rng(0).uniform(0, 512, (300, 64, 2)).astype(np.float32)
    rows = {}

    def bench(name, make, n_calls, per_call=1):
        env, step = make()
        rows.setdefault(name, []).append(_rate(lambda k: step(env, k), n_calls, per_call))

    def gym(obs_type):
        e = gym_pusht.PushTEnv(obs_type=obs_type)
        e.reset(seed=0)
        return e, lambda env, k: env.step(acts[k % 300, 0])

    def ours(obs_type):
        e = tvbid.PushTEnv(obs_type=obs_type)
        e.reset(seed=0)
        return e, lambda env, k: env.step(acts[k % 300, 0])

    def vec(obs_type):
        e = tvbid.PushTVecEnv(64, obs_type=obs_type, threads=1)
        e.reset(seed=0)
        return e, lambda env, k: env.step(acts[k % 300])

    def render(cls):
        e = cls(obs_type="state")
        e.reset(seed=0)
        e.step(acts[0, 0])
        return e, lambda env, k: env.render()

    for _ in range(reps):
        bench("gym-pusht PushTEnv, state", lambda: gym("state"), 300)
        bench("tvbid.PushTEnv, state", lambda: ours("state"), 6000)
        bench("tvbid.PushTVecEnv(64), state", lambda: vec("state"), 200, 64)
        bench("gym-pusht PushTEnv, pixels_agent_pos", lambda: gym("pixels_agent_pos"), 100)
        bench("tvbid.PushTEnv, pixels_agent_pos", lambda: ours("pixels_agent_pos"), 1500)
        bench("tvbid.PushTVecEnv(64), pixels_agent_pos", lambda: vec("pixels_agent_pos"), 20, 64)
        bench("gym-pusht render() 680 x 680", lambda: render(gym_pusht.PushTEnv), 30)
        bench("tvbid render() 680 x 680", lambda: render(tvbid.PushTEnv), 300)
    med = {k: statistics.median(v) for k, v in rows.items()}
    with capsys.disabled():
        print(f"\n  steps/s (render(): frames/s), one thread, median of {reps} interleaved repetitions")
        print("  | env | steps/s | vs gym-pusht, same observation |")
        print("  |---|---|---|")
        for k, v in med.items():
            base = (
                med["gym-pusht render() 680 x 680"]
                if "render" in k
                else med["gym-pusht PushTEnv, " + k.split(", ")[1]]
            )
            print(f"  | {k} | {v:,.0f} | {v / base:.1f}x |")
