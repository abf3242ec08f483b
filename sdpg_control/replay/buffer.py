"""A preallocated numpy ring buffer of Transitions with seeded uniform sampling."""
from typing import Any

import numpy as np

from sdpg_control import types


class ReplayBuffer:
  """Fixed-capacity FIFO store of :class:`~sdpg_control.types.Transition`.

  All memory is allocated once, in the constructor (``capacity x`` each field). ``add`` overwrites the oldest slot
  once full; ``sample`` draws ``batch_size`` indices uniformly, with replacement, from the written slots only, with a
  seeded ``numpy.random.Generator`` so that a run is reproducible and its sampling state can be checkpointed.
  """

  def __init__(self, capacity: int, obs_dim: int, act_dim: int, seed: int = 0):
    if capacity < 1:
      raise ValueError(f"replay capacity must be >= 1, got {capacity}")
    self._capacity = int(capacity)
    self._data = types.Transition.zeros(obs_dim, act_dim, leading=(self._capacity,))
    self._index = 0  # next slot to write
    self._size = 0
    self._rng = np.random.default_rng(seed)

  @property
  def capacity(self) -> int:
    return self._capacity

  def __len__(self) -> int:
    return self._size

  def add(self, transition: types.Transition) -> None:
    """Writes one unbatched transition into the next slot."""
    i = self._index
    for store, value in zip(self._data, transition):
      store[i] = value
    self._index = (i + 1) % self._capacity
    self._size = min(self._size + 1, self._capacity)

  def sample(self, batch_size: int) -> types.Transition:
    """Returns a batch [batch_size, ...] of transitions drawn uniformly from the written slots."""
    if self._size == 0:
      raise ValueError("cannot sample from an empty replay buffer")
    idx = self._rng.integers(0, self._size, size=batch_size)
    return types.Transition(*(store[idx] for store in self._data))

  # Checkpointing: plain arrays and JSON-able scalars, nothing that needs pickle.
  def save(self) -> dict[str, Any]:
    n = self._size
    return {
        "data": {name: np.array(store[:n]) for name, store in zip(types.Transition._fields, self._data)},
        "index": self._index,
        "size": n,
        "capacity": self._capacity,
        "rng": self._rng.bit_generator.state,
    }

  def restore(self, state: dict[str, Any]) -> None:
    if int(state["capacity"]) != self._capacity:
      raise ValueError(f"replay checkpoint has capacity {state['capacity']}, this buffer {self._capacity}")
    n = int(state["size"])
    for name, store in zip(types.Transition._fields, self._data):
      values = np.asarray(state["data"][name])
      if values.shape[1:] != store.shape[1:] or values.shape[0] != n:
        raise ValueError(f"replay checkpoint field {name!r} has shape {values.shape}, expected "
                         f"{(n,) + store.shape[1:]}")
      store[:n] = values
    self._size = n
    self._index = int(state["index"])
    self._rng.bit_generator.state = state["rng"]
