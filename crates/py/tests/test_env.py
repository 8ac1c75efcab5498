"""Push-T as a gymnasium environment: spaces, check_env, reset/step semantics, errors, the vector env."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tvbid


@pytest.mark.parametrize("obs_type", tvbid.OBS_TYPES)
def test_check_env_passes(obs_type):
    env = gym.make("tvbid/PushT-v0", obs_type=obs_type)
    check_env(env.unwrapped, skip_render_check=False)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)


def test_registered_like_gym_pusht():
    env = gym.make("tvbid/PushT-v0")
    assert env.spec.max_episode_steps == 300
    assert env.action_space == gym.spaces.Box(0, 512, (2,), np.float32)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float64 and obs.shape == (5,)
    assert info["is_success"] is False and set(info) >= {"pos_agent", "vel_agent", "block_pose", "goal_pose", "n_contacts", "coverage"}
    for t in range(300):
        obs, reward, terminated, truncated, info = env.step(obs[:2])  # stand still
        assert not terminated
    assert truncated and t == 299  # TimeLimit at 300 steps


def test_reset_to_state_matches_gym_pusht_docstring():
    # gym-pusht's docstring: reset_to_state [0, 10, 20, 30, 1.0] -> obs [0, 10, 57.866, 50.686, 1.0].
    env = tvbid.PushTEnv()
    obs, _ = env.reset(options={"reset_to_state": [0.0, 10.0, 20.0, 30.0, 1.0]})
    np.testing.assert_allclose(obs, [0, 10, 57.866, 50.686, 1.0], atol=1e-3)
    obs, _ = env.reset(options={"reset_to_state": [0.0, 10.0, 20.0, 30.0, 1.0], "legacy_order": False})
    np.testing.assert_allclose(obs[2:], [20, 30, 1.0], atol=1e-9)


def test_goal_pose_is_success_and_terminates():
    env = tvbid.PushTEnv()
    env.reset(options={"reset_to_state": [50.0, 50.0, 256.0, 256.0, np.pi / 4], "legacy_order": False})
    _, reward, terminated, truncated, info = env.step([50.0, 50.0])
    assert terminated and info["is_success"] and reward == 1.0 and info["coverage"] == pytest.approx(1.0)
    assert not truncated


def test_legacy_sampler_gives_diffusion_policy_starts():
    # diffusion_policy's first test seed: sampled [235, 124, 335, 128, -0.90493] -> obs [235, 124, 299.6129, 145.2016, 5.37826].
    env = tvbid.PushTEnv(reset_sampler="legacy")
    obs, _ = env.reset(seed=100000)
    np.testing.assert_allclose(obs, [235, 124, 299.6129, 145.2016, 5.37826], atol=1e-4)
    again, _ = env.reset()  # the seed is kept, as diffusion_policy's env does
    np.testing.assert_array_equal(obs, again)


def test_observation_types_agree():
    envs = {t: tvbid.PushTEnv(obs_type=t) for t in tvbid.OBS_TYPES}
    obs = {t: e.reset(seed=5)[0] for t, e in envs.items()}
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(0, 512, 2)
        obs = {t: e.step(a)[0] for t, e in envs.items()}
    agent = obs["state"][:2]
    np.testing.assert_array_equal(obs["environment_state_agent_pos"]["agent_pos"], agent)
    np.testing.assert_array_equal(obs["keypoints"][18:], agent.astype(np.float32))
    assert obs["keypoints"].dtype == np.float32 and obs["environment_state_agent_pos"]["environment_state"].shape == (16,)


def test_render_is_an_rgb_frame():
    env = tvbid.PushTEnv(render_size=96)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (96, 96, 3) and frame.dtype == np.uint8
    assert (frame == 255).all(axis=2).mean() > 0.3  # mostly white background
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert tvbid.PushTEnv(render_mode=None).render() is None


@pytest.mark.parametrize(
    "bad, text",
    [([np.nan, 0.0], "finite"), ([1.0, 2.0, 3.0], "action"), ("xy", "action")],
)
def test_bad_actions_raise(bad, text):
    env = tvbid.PushTEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=text):
        env.step(bad)


def test_bad_constructor_arguments_raise():
    with pytest.raises(ValueError, match="obs_type"):
        tvbid.PushTEnv(obs_type="rgb")
    with pytest.raises(ValueError, match="observation_width must be in 1..=4096, got 0"):
        tvbid.PushTEnv(obs_type="pixels", observation_width=0)
    with pytest.raises(ValueError, match="observation_height"):
        tvbid.PushTVecEnv(2, obs_type="pixels_agent_pos", observation_height=5000)
    with pytest.raises(ValueError, match="render width"):
        tvbid.PushTEnv(render_size=0).render()
    with pytest.raises(ValueError, match="reset_sampler"):
        tvbid.PushTEnv(reset_sampler="uniform")
    with pytest.raises(ValueError, match="reset_to_state"):
        tvbid.PushTEnv().reset(options={"reset_to_state": [1.0, 2.0]})
    with pytest.raises(ValueError, match="finite"):
        tvbid.PushTEnv().reset(options={"reset_to_state": [1.0, 2.0, 3.0, np.inf, 0.0]})
    with pytest.raises(ValueError, match="num_envs"):
        tvbid.PushTVecEnv(0)
    venv = tvbid.PushTVecEnv(3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: expected shape \[3, 2\]"):
        venv.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"actions\[1\]\[0\] must be finite"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.0]]))


def _rollout_single(seed, actions, n):
    envs = [tvbid.PushTEnv() for _ in range(n)]
    obs = [e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]
    out = [np.stack(obs)]
    for a in actions:
        out.append(np.stack([e.step(a[i])[0] for i, e in enumerate(envs)]))
    return np.stack(out)


def test_vector_env_matches_single_envs_and_is_thread_independent():
    n, steps = 6, 40
    actions = np.random.default_rng(7).uniform(0, 512, (steps, n, 2)).astype(np.float32)
    expected = _rollout_single(10, actions, n)
    for threads in (1, 2):
        venv = tvbid.PushTVecEnv(n, threads=threads, max_episode_steps=10**6)
        obs, _ = venv.reset(seed=10)
        got = [obs]
        for a in actions:
            got.append(venv.step(a)[0])
        np.testing.assert_array_equal(np.stack(got), expected)


def test_vector_env_next_step_autoreset():
    venv = tvbid.PushTVecEnv(2, max_episode_steps=3)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = venv.reset(seed=0)
    a = obs[:, :2].astype(np.float32)  # stand still
    for _ in range(3):
        obs, reward, term, trunc, info = venv.step(a)
    assert trunc.all() and not term.any() and info["coverage"].shape == (2,)
    # The next step resets both (reward 0, not done) to the next draw of each environment's generator.
    single = tvbid.PushTEnv()
    single.reset(seed=0)
    second, _ = single.reset()
    obs, reward, term, trunc, _ = venv.step(a)
    assert (reward == 0).all() and not trunc.any() and not term.any()
    np.testing.assert_array_equal(obs[0], second)


def test_vector_env_spaces_and_dict_observations():
    venv = tvbid.PushTVecEnv(4, obs_type="environment_state_agent_pos")
    obs, _ = venv.reset(seed=1)
    assert obs["environment_state"].shape == (4, 16) and obs["agent_pos"].shape == (4, 2)
    assert venv.observation_space.contains(obs)
    obs, *_ = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs)
    venv = gym.make_vec("tvbid/PushT-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 5)
