"""A counter of steps and episodes, shared by loops and the driver, saveable with a checkpoint."""
from typing import Mapping


class Counter:
  """Named integer counts (``train_steps``, ``train_episodes``, ``learner_steps``, ...)."""

  def __init__(self):
    self._counts: dict[str, int] = {}

  def increment(self, **deltas: int) -> Mapping[str, int]:
    for key, delta in deltas.items():
      self._counts[key] = self._counts.get(key, 0) + int(delta)
    return self.get_counts()

  def get(self, key: str) -> int:
    return self._counts.get(key, 0)

  def get_counts(self) -> Mapping[str, int]:
    return dict(self._counts)

  def save(self) -> dict:
    return dict(self._counts)

  def restore(self, state: Mapping[str, int]) -> None:
    self._counts = {k: int(v) for k, v in state.items()}
