"""The small interfaces that agents, loops and the experiment driver talk through (after Acme)."""
import abc
from typing import Any, Mapping, Sequence

import dm_env
import numpy as np


class Actor(abc.ABC):
  """Acts in an environment and, optionally, feeds what it saw to replay."""

  @abc.abstractmethod
  def select_action(self, observation: np.ndarray) -> np.ndarray:
    """Returns a canonical action [A] in [-1, 1] for a flat observation [O]."""

  @abc.abstractmethod
  def observe_first(self, timestep: dm_env.TimeStep) -> None:
    """Sees the first timestep of an episode."""

  @abc.abstractmethod
  def observe(self, action: np.ndarray, next_timestep: dm_env.TimeStep) -> None:
    """Sees the action taken and the timestep that followed it."""

  def update(self) -> None:
    """Lets the actor (or the learner behind it) make progress after an env step; no-op by default."""


class VariableSource(abc.ABC):
  """Something that holds the current variables (network parameters) of an agent."""

  @abc.abstractmethod
  def get_variables(self, names: Sequence[str]) -> list[Any]:
    """Returns the named variables (e.g. ``["policy"]``), in the order asked."""


class Saveable(abc.ABC):
  """State that a checkpoint can hold: a pytree of numpy-convertible arrays and plain scalars."""

  @abc.abstractmethod
  def save(self) -> Any:
    """Returns the state as a pytree."""

  @abc.abstractmethod
  def restore(self, state: Any) -> None:
    """Restores the state returned by :meth:`save`."""


class Learner(VariableSource, Saveable):
  """Updates parameters from replayed data."""

  @abc.abstractmethod
  def step(self) -> Mapping[str, float]:
    """Performs one update and returns its metrics (the caller logs them)."""

  def step_many(self, num_updates: int) -> Mapping[str, np.ndarray]:
    """Performs ``num_updates`` updates, as that many :meth:`step` calls would, and returns each one's metrics on
    the host, stacked: ``{name: [num_updates]}``. A learner may fuse them into fewer calls (same result)."""
    metrics = [self.step() for _ in range(num_updates)]
    return {key: np.stack([np.asarray(m[key]) for m in metrics]) for key in metrics[0]} if metrics else {}
