"""A tiny, fast, deterministic dm_env environment with flat observations and canonical actions."""
from typing import Sequence

import dm_env
import numpy as np
from dm_env import specs


class FakeEnvironment(dm_env.Environment):
  """Episodes of ``episode_length`` steps; the reward of step k (1-based) is ``rewards[k - 1]``.

  If ``terminal`` the last step is a true termination (discount 0), else a truncation (discount 1). Observations are
  ``[k, k, ...]`` (float32, ``obs_dim`` long) so a test can read the step index back from them. When ``rewards`` is
  None the reward is ``-mean(action**2)`` (an easy task: act with zeros).
  """

  def __init__(self, obs_dim: int = 3, act_dim: int = 2, episode_length: int = 10,
               rewards: Sequence[float] | None = None, terminal: bool = False):
    self._obs_dim, self._act_dim = obs_dim, act_dim
    self._length = episode_length
    self._rewards = None if rewards is None else list(rewards)
    self._terminal = terminal
    self._k = 0

  def _obs(self) -> np.ndarray:
    return np.full((self._obs_dim,), self._k, np.float32)

  def reset(self) -> dm_env.TimeStep:
    self._k = 0
    return dm_env.restart(self._obs())

  def step(self, action) -> dm_env.TimeStep:
    self._k += 1
    action = np.asarray(action, np.float32)
    if self._rewards is None:
      reward = float(-np.mean(action ** 2))
    else:
      reward = float(self._rewards[self._k - 1])
    reward = np.float32(reward)
    if self._k >= self._length:
      if self._terminal:
        return dm_env.termination(reward, self._obs())
      return dm_env.truncation(reward, self._obs(), discount=np.float32(1.0))
    return dm_env.transition(reward, self._obs(), discount=np.float32(1.0))

  def observation_spec(self):
    return specs.Array((self._obs_dim,), np.float32, name="observation")

  def action_spec(self):
    return specs.BoundedArray((self._act_dim,), np.float32, -1.0, 1.0, name="action")

  def reward_spec(self):
    return specs.Array((), np.float32, name="reward")

  def discount_spec(self):
    return specs.BoundedArray((), np.float32, 0.0, 1.0, name="discount")
