"""Observation and action spaces: gym-pusht's (pixels included), plus diffusion_policy's 20-d keypoint observation."""

import numpy as np
from gymnasium import spaces


def action_space():
    """gym-pusht's action space: an absolute agent target in the 512 x 512 pixel world."""
    return spaces.Box(low=0, high=512, shape=(2,), dtype=np.float32)


def observation_space(obs_type, observation_width=96, observation_height=96):
    """The single-environment observation space of ``obs_type`` (gym-pusht's bounds and dtypes; pixel
    images are ``observation_height x observation_width x 3`` uint8)."""
    if obs_type == "state":
        return spaces.Box(
            low=np.array([0, 0, 0, 0, 0]),
            high=np.array([512, 512, 512, 512, 2 * np.pi]),
            dtype=np.float64,
        )
    if obs_type == "environment_state_agent_pos":
        return spaces.Dict(
            {
                "environment_state": spaces.Box(low=np.zeros(16), high=np.full((16,), 512), dtype=np.float64),
                "agent_pos": spaces.Box(low=np.array([0, 0]), high=np.array([512, 512]), dtype=np.float64),
            }
        )
    if obs_type == "keypoints":
        # 9 block keypoints (x, y) then the agent (x, y), float32 like diffusion_policy's datasets.
        return spaces.Box(low=0, high=512, shape=(20,), dtype=np.float32)
    pixels = spaces.Box(low=0, high=255, shape=(observation_height, observation_width, 3), dtype=np.uint8)
    if obs_type == "pixels":
        return pixels
    if obs_type == "pixels_agent_pos":
        return spaces.Dict(
            {
                "pixels": pixels,
                "agent_pos": spaces.Box(low=np.array([0, 0]), high=np.array([512, 512]), dtype=np.float64),
            }
        )
    raise ValueError(
        f"unknown obs_type {obs_type!r}; valid: state, environment_state_agent_pos, keypoints, pixels, "
        "pixels_agent_pos"
    )


def wrap_obs(obs_type, raw):
    """The core's raw observation as gymnasium sees it (dicts for the two-part types)."""
    if obs_type == "environment_state_agent_pos":
        return {"environment_state": raw[0], "agent_pos": raw[1]}
    if obs_type == "pixels_agent_pos":
        return {"pixels": raw[0], "agent_pos": raw[1]}
    return raw


def gym_pusht_reset_state(rng):
    """gym-pusht 0.1.8's reset draw from a numpy Generator (same calls, same order)."""
    return np.array(
        [
            rng.integers(50, 450),
            rng.integers(50, 450),
            rng.integers(100, 400),
            rng.integers(100, 400),
            rng.uniform(-np.pi, np.pi),
        ],
        dtype=np.float64,
    )


SAMPLERS = ("gym-pusht", "legacy")


def check_sampler(reset_sampler):
    """Validates a ``reset_sampler`` name."""
    if reset_sampler not in SAMPLERS:
        raise ValueError(f"unknown reset_sampler {reset_sampler!r}; valid: {', '.join(SAMPLERS)}")
