"""The thin Learner shell that every agent of this toolkit shares around its pure, jitted ``update``."""
from typing import Any, Callable, Mapping, NamedTuple, Sequence

import jax
import numpy as np

from sdpg_control import core, types

UpdateFn = Callable[[Any, types.Transition], tuple[Any, Mapping[str, Any]]]


class JaxLearner(core.Learner):
  """Samples a batch, runs ``update(state, batch) -> (state, metrics)`` (jitted once) and returns the metrics.

  ``variables`` maps names (``"policy"``, ``"critic"``) to functions of the state, for :meth:`get_variables`.
  ``state`` is a NamedTuple of arrays (params, target params, optimiser states, PRNG key, step counter).
  """

  def __init__(self, update: UpdateFn, initial_state: NamedTuple, sample: Callable[[], types.Transition],
               variables: Mapping[str, Callable[[Any], Any]]):
    self._update = jax.jit(update)
    self._state = initial_state
    self._sample = sample
    self._variables = dict(variables)

  @property
  def state(self):
    return self._state

  def step(self) -> Mapping[str, float]:
    self._state, metrics = self._update(self._state, self._sample())
    return metrics

  def get_variables(self, names: Sequence[str]) -> list[Any]:
    return [self._variables[name](self._state) for name in names]

  def save(self) -> Any:
    return jax.tree_util.tree_map(np.asarray, self._state)

  def restore(self, state: Any) -> None:
    expected = jax.tree_util.tree_structure(self._state)
    got = jax.tree_util.tree_structure(state)
    if expected != got:
      raise ValueError(f"learner checkpoint does not match this agent's state: expected {expected}, got {got}")
    for a, b in zip(jax.tree_util.tree_leaves(self._state), jax.tree_util.tree_leaves(state)):
      if np.shape(a) != np.shape(b):
        raise ValueError(f"learner checkpoint has an array of shape {np.shape(b)} where {np.shape(a)} is expected "
                         "(different network sizes?)")
    self._state = jax.tree_util.tree_map(jax.numpy.asarray, state)
