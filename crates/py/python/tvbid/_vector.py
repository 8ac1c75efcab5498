"""``PushTVecEnv``: n Push-T environments stepped in one Rust call, with gymnasium's ``VectorEnv`` API."""

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from ._spaces import action_space, check_sampler, gym_pusht_reset_state, observation_space, wrap_obs


class PushTVecEnv(VectorEnv):
    """``num_envs`` Push-T environments; ``step(actions[n, 2])`` steps all of them in one Rust call.

    Next-step autoreset (gymnasium's default): after an environment terminates (success) or truncates
    (``max_episode_steps``), the next ``step`` resets it instead and returns its first observation with
    reward 0. Environment i draws its starts from its own generator seeded with ``seed + i``, so
    ``PushTVecEnv(n).reset(seed=s)`` starts like ``SyncVectorEnv`` of n ``PushTEnv``\\ s reset with
    ``seed=s``. ``threads > 1`` steps the environments on a thread pool (identical results).
    ``info`` holds ``is_success`` and ``coverage`` arrays (with their ``_`` masks).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        num_envs,
        obs_type="state",
        max_episode_steps=300,
        threads=1,
        render_mode=None,
        render_size=680,
        reset_sampler="gym-pusht",
        observation_width=96,
        observation_height=96,
    ):
        check_sampler(reset_sampler)
        self.observation_width = int(observation_width)
        self.observation_height = int(observation_height)
        self._core = _core.VecPushTCore(
            int(num_envs), obs_type, int(max_episode_steps), int(threads), self.observation_width, self.observation_height
        )
        self.num_envs = int(num_envs)
        self.obs_type = obs_type
        self.render_mode = render_mode
        self.render_size = int(render_size)
        self.reset_sampler = reset_sampler
        self.single_observation_space = observation_space(obs_type, self.observation_width, self.observation_height)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = [None] * self.num_envs
        self._legacy_seeds = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._ones = np.ones(self.num_envs, dtype=bool)

    def _obs(self, raw):
        return wrap_obs(self.obs_type, raw)

    def _sample(self, i):
        if self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(None)
        if self.reset_sampler == "legacy":
            if self._legacy_seeds[i] is None:
                self._legacy_seeds[i] = int(self._rngs[i].integers(0, 25536))
            return np.array(_core.legacy_reset_state(self._legacy_seeds[i]))
        return gym_pusht_reset_state(self._rngs[i])

    def reset(self, *, seed=None, options=None):
        """Resets every environment. ``seed``: an int (environment i gets ``seed + i``) or a list of n;
        ``options={"reset_to_state": [n, 5] or [5]}`` sets the states instead of sampling them."""
        super().reset(seed=seed if isinstance(seed, int) else None)
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected an int or {self.num_envs} seeds, got {len(seeds)}")
            for i, s in enumerate(seeds):
                self._rngs[i], _ = seeding.np_random(s)
                self._legacy_seeds[i] = s if self.reset_sampler == "legacy" else None
        options = options or {}
        if options.get("reset_to_state") is not None:
            states = np.broadcast_to(np.asarray(options["reset_to_state"], dtype=np.float64), (self.num_envs, 5))
        else:
            states = np.stack([self._sample(i) for i in range(self.num_envs)])
        raw = self._core.reset(states, bool(options.get("legacy_order", True)))
        self._autoreset[:] = False
        return self._obs(raw), {}

    def step(self, actions):
        """Steps every environment (or autoresets those that finished at the previous step)."""
        if self._autoreset.any():
            states = np.zeros((self.num_envs, 5))
            for i in np.flatnonzero(self._autoreset):
                states[i] = self._sample(i)
            out = self._core.step(actions, self._autoreset, states)
        else:
            out = self._core.step(actions)
        raw, reward, terminated, truncated, coverage = out
        self._autoreset = terminated | truncated
        infos = {"is_success": terminated.copy(), "_is_success": self._ones, "coverage": coverage, "_coverage": self._ones}
        return self._obs(raw), reward, terminated, truncated, infos

    def render(self):
        """A tuple of RGB frames, one per environment (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        return tuple(self._core.render(i, self.render_size) for i in range(self.num_envs))
