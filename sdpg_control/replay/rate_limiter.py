"""The learner/actor ratio as a config value: how many updates are due after each insert."""


class RateLimiter:
  """Deterministic updates-per-insert schedule with a minimum replay size.

  After ``num_inserts`` transitions, the learner is owed ``floor((num_inserts - min_replay_size + 1) *
  updates_per_insert)`` updates in all (none before ``min_replay_size`` transitions are stored). Acme's
  ``samples_per_insert`` is ``updates_per_insert * batch_size``: :meth:`from_samples_per_insert` converts. The schedule
  depends on counts only, never on wall-clock speed, so a run is reproducible and resumable.
  """

  def __init__(self, updates_per_insert: float, min_replay_size: int):
    if updates_per_insert <= 0:
      raise ValueError(f"updates_per_insert must be > 0, got {updates_per_insert}")
    if min_replay_size < 1:
      raise ValueError(f"min_replay_size must be >= 1, got {min_replay_size}")
    self.updates_per_insert = float(updates_per_insert)
    self.min_replay_size = int(min_replay_size)

  @classmethod
  def from_samples_per_insert(cls, samples_per_insert: float, batch_size: int, min_replay_size: int):
    return cls(samples_per_insert / batch_size, min_replay_size)

  def total_updates_due(self, num_inserts: int) -> int:
    if num_inserts < self.min_replay_size:
      return 0
    # A small epsilon keeps exact ratios (0.125 * 8 = 1) from flooring below because of float rounding.
    return int((num_inserts - self.min_replay_size + 1) * self.updates_per_insert + 1e-9)

  def updates_due(self, num_inserts: int, num_updates_done: int) -> int:
    """How many updates to run now, after ``num_inserts`` inserts and ``num_updates_done`` updates."""
    return max(0, self.total_updates_due(num_inserts) - num_updates_done)
