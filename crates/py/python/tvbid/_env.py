"""``PushTEnv``: Push-T (Rust, ``pusht-sim``) as a ``gymnasium.Env`` with gym-pusht's interface."""

import numpy as np
import gymnasium as gym

from . import _core
from ._spaces import action_space, check_sampler, gym_pusht_reset_state, observation_space, wrap_obs

GOAL_POSE = np.array([256.0, 256.0, np.pi / 4])
_NO_LIMIT = 2**32 - 1


class PushTEnv(gym.Env):
    """Push-T with gym-pusht's spaces, reward, ``terminated`` (= success), ``info`` and reset options.

    Args:
        obs_type: ``"state"``, ``"environment_state_agent_pos"``, ``"pixels"`` (gym-pusht's image:
            ``observation_height x observation_width x 3`` uint8), ``"pixels_agent_pos"`` (dict of
            ``pixels`` and ``agent_pos``) or ``"keypoints"`` (the 20-d diffusion_policy observation:
            9 block keypoints then the agent, float32).
        render_mode: ``"rgb_array"`` (default, as gym-pusht) or ``None``.
        render_size: side of the square frame of ``render()`` (gym-pusht: 680).
        observation_width, observation_height: size of the pixel observation (gym-pusht: 96 x 96).
        visualization_width, visualization_height: size of ``render()``'s frame, as gym-pusht names
            it (default: ``render_size``).
        reset_sampler: ``"gym-pusht"`` (default: gym-pusht 0.1.8's draw from ``self.np_random``, so
            ``reset(seed=s)`` gives gym-pusht's start) or ``"legacy"`` (diffusion_policy's numpy
            ``RandomState(seed)`` draw, the paper's evaluation starts; the seed is kept across resets).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        obs_type="state",
        render_mode="rgb_array",
        render_size=680,
        reset_sampler="gym-pusht",
        observation_width=96,
        observation_height=96,
        visualization_width=None,
        visualization_height=None,
    ):
        super().__init__()
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        check_sampler(reset_sampler)
        self.obs_type = obs_type
        self.observation_width = int(observation_width)
        self.observation_height = int(observation_height)
        self._core = _core.PushTCore(obs_type, _NO_LIMIT, self.observation_width, self.observation_height)
        self.observation_space = observation_space(obs_type, self.observation_width, self.observation_height)
        self.action_space = action_space()
        self.render_mode = render_mode
        self.render_size = int(render_size)
        self.visualization_width = int(visualization_width if visualization_width is not None else render_size)
        self.visualization_height = int(visualization_height if visualization_height is not None else render_size)
        self.reset_sampler = reset_sampler
        self.success_threshold = 0.95
        self._legacy_seed = None

    def _obs(self, raw):
        return wrap_obs(self.obs_type, raw)

    def _info(self):
        c = self._core
        return {
            "pos_agent": np.array(c.agent_pos()),
            "vel_agent": np.array(c.agent_vel()),
            "block_pose": np.array(c.block_pose()),
            "goal_pose": GOAL_POSE.copy(),
            # gym-pusht's formula, divisor 1000 included (its precedence bug), for drop-in parity.
            "n_contacts": int(np.ceil(c.n_contact_points() / 1000)),
        }

    def reset(self, seed=None, options=None):
        """Resets; ``options={"reset_to_state": [ax, ay, bx, by, angle]}`` sets the state (gym-pusht's
        position-then-angle order; add ``"legacy_order": False`` for the dataset's angle-then-position)."""
        super().reset(seed=seed)
        options = options or {}
        if options.get("reset_to_state") is not None:
            state = np.asarray(options["reset_to_state"], dtype=np.float64)
        elif self.reset_sampler == "legacy":
            if seed is not None:
                self._legacy_seed = int(seed)
            elif self._legacy_seed is None:
                self._legacy_seed = int(self.np_random.integers(0, 25536))
            state = np.array(_core.legacy_reset_state(self._legacy_seed))
        else:
            state = gym_pusht_reset_state(self.np_random)
        raw = self._core.reset_to_state(state, bool(options.get("legacy_order", True)))
        info = self._info()
        info["is_success"] = False
        info["coverage"] = self._core.coverage()
        return self._obs(raw), info

    def step(self, action):
        raw, reward, coverage, success, _ = self._core.step(action)
        info = self._info()
        info["is_success"] = success
        info["coverage"] = coverage
        return self._obs(raw), reward, success, False, info

    def render(self):
        """gym-pusht's ``render()`` frame ``[visualization_height, visualization_width, 3]`` (uint8,
        680 x 680 by default) with the last action as a red cross."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None")
            return None
        return self._core.render(self.visualization_width, self.visualization_height)
