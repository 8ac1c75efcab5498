"""A Python eval loop with TV-BID: sample N chunks, pick one, step the env AH times (README example).

The "policy" is a stand-in so the example runs anywhere: it plans a straight push towards the block's
centre of gravity and adds noise per chunk (the weak policy adds more). Replace `sample_chunks` with
your policy's sampler (N chunks of PH actions in pixels).
"""

import gymnasium as gym
import numpy as np

import tvbid

N, PH, AH = 16, 5, 2
rng = np.random.default_rng(0)


def sample_chunks(obs, n, noise):
    """n chunks [n, PH, 2]: 12 px steps from the agent towards the block's centre of gravity, plus noise."""
    agent, block, angle = obs[:2], obs[2:4], obs[4]
    cog = block + np.array([-np.sin(angle), np.cos(angle)]) * 45.0  # body origin + R(angle) (0, 45)
    d = (cog - agent) / max(np.linalg.norm(cog - agent), 1e-9)
    plan = agent + np.outer(np.arange(1, PH + 1), d * 12.0)
    return (plan[None] + rng.normal(0, noise, (n, PH, 2))).astype(np.float32)


env = gym.make("tvbid/PushT-v0", obs_type="state")
sel = tvbid.Selector("tv-bid", ah=AH, s=1.0, bins=12, gamma=0.9, decay=0.9)
for episode in range(3):
    obs, info = env.reset(seed=episode)
    sel.reset()
    sigmas, best, done, t = [], 0.0, False, 0
    while not done:
        strong = sample_chunks(obs, N, noise=4.0)
        weak = sample_chunks(obs, N, noise=12.0)
        chunk = strong[sel.select(strong, weak)]  # the prior and TVD history are kept by the selector
        sigmas.append(sel.sigma)
        for action in chunk[:AH]:
            obs, reward, terminated, truncated, info = env.step(action)
            best, t = max(best, info["coverage"]), t + 1
            if done := terminated or truncated:
                break
    print(f"episode {episode}: {t} steps, max coverage {best:.3f}, success {info['is_success']}, "
          f"mean sigma {np.mean(sigmas):.3f} over {len(sigmas)} decisions")
