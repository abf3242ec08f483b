"""The n-step adder: turns a stream of dm_env timesteps into n-step Transitions.

For the step from ``o_t`` with action ``a_t`` followed by timesteps ``(r_{t+k}, d_{t+k}, o_{t+k})``, ``k = 1..m``,
``m = min(n, steps left in the episode)``, it writes::

  reward   = sum_{k=1..m} gamma**(k-1) * (d_{t+1} * ... * d_{t+k-1}) * r_{t+k}
  discount = gamma**m * d_{t+1} * ... * d_{t+m}
  next_observation = o_{t+m}

The environment's discount decides bootstrapping, never the ``last()`` flag alone: a true terminal (``d = 0``) writes
``discount = 0``; a time-limit truncation (dm_control's ``LAST`` with ``d = 1``) keeps ``gamma**m`` and bootstraps from
the final observation. At an episode's end the pending steps are flushed with their shorter tails (``m < n``).
"""
import collections
from typing import Any, Callable

import dm_env
import numpy as np

from sdpg_control import types


class NStepAdder:
  """Writes n-step transitions into ``sink`` (usually ``ReplayBuffer.add``)."""

  def __init__(self, sink: Callable[[types.Transition], None], n_step: int, discount: float):
    if n_step < 1:
      raise ValueError(f"n_step must be >= 1, got {n_step}")
    if not 0.0 <= discount <= 1.0:
      raise ValueError(f"discount must be in [0, 1], got {discount}")
    self._sink = sink
    self._n = int(n_step)
    self._gamma = float(discount)
    self._observation = None  # o_t of the newest step, None before observe_first
    # Each pending entry: (o_t, a_t, [r_{t+1}, ...], [d_{t+1}, ...]); rewards and discounts grow as steps arrive.
    self._pending: collections.deque = collections.deque()
    self._last_observation = None

  def add_first(self, timestep: dm_env.TimeStep) -> None:
    """Starts an episode. Pending steps of an episode that never reached its end are dropped."""
    self._pending.clear()
    self._observation = np.asarray(timestep.observation, np.float32)

  def add(self, action: np.ndarray, next_timestep: dm_env.TimeStep) -> None:
    """Records ``a_t`` and the timestep it led to; writes every transition that is now complete."""
    if self._observation is None:
      raise RuntimeError("NStepAdder.add called before add_first")
    r = float(next_timestep.reward)
    d = float(next_timestep.discount)
    self._pending.append((self._observation, np.asarray(action, np.float32), [], []))
    for _, _, rewards, discounts in self._pending:
      rewards.append(r)
      discounts.append(d)
    self._observation = np.asarray(next_timestep.observation, np.float32)
    if len(self._pending) == self._n:
      self._write(self._pending.popleft())
    if next_timestep.last():
      while self._pending:
        self._write(self._pending.popleft())
      self._observation = None

  def _write(self, entry) -> None:
    o_t, a_t, rewards, discounts = entry
    reward, factor = 0.0, 1.0  # factor = gamma**(k-1) * d_{t+1} ... d_{t+k-1}
    for r, d in zip(rewards, discounts):
      reward += factor * r
      factor *= self._gamma * d
    self._sink(types.Transition(
        observation=o_t, action=a_t, reward=np.float32(reward), discount=np.float32(factor),
        next_observation=self._observation))

  # Checkpointing: the pending steps as arrays, so a resumed run continues mid-episode exactly.
  def save(self) -> dict[str, Any]:
    k = len(self._pending)
    return {
        "has_observation": self._observation is not None,
        "observation": None if self._observation is None else np.array(self._observation),
        "pending_observations": [np.array(e[0]) for e in self._pending],
        "pending_actions": [np.array(e[1]) for e in self._pending],
        "pending_rewards": [list(e[2]) for e in self._pending],
        "pending_discounts": [list(e[3]) for e in self._pending],
        "num_pending": k,
    }

  def restore(self, state: dict[str, Any]) -> None:
    self._observation = (np.asarray(state["observation"], np.float32) if state["has_observation"] else None)
    self._pending = collections.deque(
        (np.asarray(o, np.float32), np.asarray(a, np.float32), [float(x) for x in r], [float(x) for x in d])
        for o, a, r, d in zip(state["pending_observations"], state["pending_actions"],
                              state["pending_rewards"], state["pending_discounts"]))
