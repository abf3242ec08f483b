"""dm_env wrappers: flat float32 observations, canonical [-1, 1] actions, action repeat."""
from typing import Any

import dm_env
import numpy as np
from dm_env import specs


class Wrapper(dm_env.Environment):
  """Forwards everything to the wrapped environment; subclasses override what they change."""

  def __init__(self, environment: dm_env.Environment):
    self._environment = environment

  def reset(self) -> dm_env.TimeStep:
    return self._environment.reset()

  def step(self, action) -> dm_env.TimeStep:
    return self._environment.step(action)

  def observation_spec(self):
    return self._environment.observation_spec()

  def action_spec(self):
    return self._environment.action_spec()

  def reward_spec(self):
    return self._environment.reward_spec()

  def discount_spec(self):
    return self._environment.discount_spec()

  def close(self):
    return self._environment.close()

  def __getattr__(self, name: str) -> Any:
    # Reach the inner environment's attributes (``physics``, ``task``) through any stack of wrappers.
    if name.startswith("__"):
      raise AttributeError(name)
    return getattr(self._environment, name)


class FlattenObservation(Wrapper):
  """Concatenates the observation dict, in spec order, into one float32 vector [O]."""

  def __init__(self, environment: dm_env.Environment):
    super().__init__(environment)
    spec = environment.observation_spec()
    self._keys = list(spec.keys()) if isinstance(spec, dict) else None
    if self._keys is None:
      size = int(np.prod(spec.shape))
    else:
      size = sum(int(np.prod(spec[k].shape)) for k in self._keys)
    self._spec = specs.Array((size,), np.float32, name="observation")

  def _flatten(self, observation) -> np.ndarray:
    if self._keys is None:
      return np.asarray(observation, np.float32).reshape(-1)
    return np.concatenate([np.asarray(observation[k], np.float32).reshape(-1) for k in self._keys])

  def _convert(self, timestep: dm_env.TimeStep) -> dm_env.TimeStep:
    return timestep._replace(observation=self._flatten(timestep.observation))

  def reset(self):
    return self._convert(self._environment.reset())

  def step(self, action):
    return self._convert(self._environment.step(action))

  def observation_spec(self):
    return self._spec


class CanonicalAction(Wrapper):
  """Takes actions in [-1, 1] and maps them affinely to the task's bounds.

  Out-of-range actions are *clipped* to [-1, 1] (as Acme's canonical-spec wrapper does: exploration noise may push an
  action past the bound); a non-finite action or one of the wrong shape is rejected with ``ValueError``.
  """

  def __init__(self, environment: dm_env.Environment):
    super().__init__(environment)
    inner = environment.action_spec()
    self._low = np.asarray(inner.minimum, np.float64) * np.ones(inner.shape)
    self._high = np.asarray(inner.maximum, np.float64) * np.ones(inner.shape)
    if not (np.all(np.isfinite(self._low)) and np.all(np.isfinite(self._high))):
      raise ValueError(f"CanonicalAction needs finite action bounds, got {inner!r}")
    self._inner_dtype = inner.dtype
    self._spec = specs.BoundedArray(inner.shape, np.float32, -np.ones(inner.shape, np.float32),
                                    np.ones(inner.shape, np.float32), name="action")

  def step(self, action):
    action = np.asarray(action, np.float64)
    if action.shape != self._spec.shape:
      raise ValueError(f"action has shape {action.shape}, expected {self._spec.shape}")
    if not np.all(np.isfinite(action)):
      raise ValueError(f"action must be finite, got {action}")
    action = np.clip(action, -1.0, 1.0)
    scaled = self._low + (action + 1.0) * 0.5 * (self._high - self._low)
    return self._environment.step(scaled.astype(self._inner_dtype))

  def action_spec(self):
    return self._spec


class ActionRepeat(Wrapper):
  """Repeats each action ``num_repeats`` times: rewards are summed, discounts multiplied, stops at an episode end."""

  def __init__(self, environment: dm_env.Environment, num_repeats: int):
    super().__init__(environment)
    if num_repeats < 1:
      raise ValueError(f"action_repeat must be >= 1, got {num_repeats}")
    self._num_repeats = num_repeats

  def step(self, action):
    reward, discount = 0.0, 1.0
    for _ in range(self._num_repeats):
      timestep = self._environment.step(action)
      reward += discount * (timestep.reward or 0.0)
      discount *= timestep.discount if timestep.discount is not None else 1.0
      if timestep.last():
        break
    return timestep._replace(reward=np.float32(reward), discount=np.float32(discount))


class SinglePrecision(Wrapper):
  """Casts reward and discount to float32 (observations are handled by FlattenObservation)."""

  def _convert(self, timestep: dm_env.TimeStep) -> dm_env.TimeStep:
    reward = None if timestep.reward is None else np.float32(timestep.reward)
    discount = None if timestep.discount is None else np.float32(timestep.discount)
    return timestep._replace(reward=reward, discount=discount)

  def reset(self):
    return self._convert(self._environment.reset())

  def step(self, action):
    return self._convert(self._environment.step(action))

  def reward_spec(self):
    return specs.Array((), np.float32, name="reward")

  def discount_spec(self):
    return specs.BoundedArray((), np.float32, 0.0, 1.0, name="discount")
