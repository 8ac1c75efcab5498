"""TV-BID action-chunk selection for any Python policy, and Push-T as a fast gymnasium environment.

Selection (the Rust crates ``tvd`` and ``bid``)::

    sel = tvbid.Selector("tv-bid", ah=1, s=1.0, bins=12, gamma=0.9, decay=0.9)
    i = sel.select(strong, weak)      # strong [N, PH, 2], weak [M, PH, 2] -> chosen index
    sel.sigma, sel.tvd                # after a call; sel.reset() between episodes

Environment (the Rust crate ``pusht-sim``)::

    env = gymnasium.make("tvbid/PushT-v0", obs_type="state")      # or "pixels_agent_pos", ...
    venv = tvbid.PushTVecEnv(64, obs_type="pixels_agent_pos")     # one (64, 96, 96, 3) array per step
"""

import gymnasium as _gym

from ._core import (
    OBS_TYPES,
    PARAM_NAMES,
    SELECTORS,
    Selector,
    __version__,
    default_params,
    legacy_reset_state,
    pairwise_tvd,
    sigma,
    sliding_window_tvd,
    tvd,
)
from ._env import PushTEnv
from ._vector import PushTVecEnv

__all__ = [
    "OBS_TYPES",
    "PARAM_NAMES",
    "SELECTORS",
    "PushTEnv",
    "PushTVecEnv",
    "Selector",
    "__version__",
    "default_params",
    "legacy_reset_state",
    "pairwise_tvd",
    "sigma",
    "sliding_window_tvd",
    "tvd",
]

ENV_ID = "tvbid/PushT-v0"

if ENV_ID not in _gym.registry:
    _gym.register(
        id=ENV_ID,
        entry_point="tvbid._env:PushTEnv",
        vector_entry_point="tvbid._vector:PushTVecEnv",
        max_episode_steps=300,
        kwargs={"obs_type": "state"},
    )
