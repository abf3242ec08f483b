"""The thin Learner shell that every agent of this toolkit shares around its pure, jitted ``update``."""
from typing import Any, Callable, Mapping, NamedTuple, Optional, Sequence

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
               variables: Mapping[str, Callable[[Any], Any]], diagnostics: Optional[Callable] = None):
    self._update = jax.jit(update)
    self._diagnostics = None if diagnostics is None else jax.jit(diagnostics)
    self._last_batch = None
    self._state = initial_state
    self._sample = sample
    self._variables = dict(variables)

  @property
  def state(self):
    return self._state

  def step(self) -> Mapping[str, float]:
    self._last_batch = self._sample()
    self._state, metrics = self._update(self._state, self._last_batch)
    return metrics

  def diagnose(self) -> Mapping[str, Any]:
    """Metrics too costly for every update (``diagnostics(state, batch)``, jitted) on the last update's batch, so
    that they draw no random numbers; {} if the agent has none or no update ran yet.

    The driver calls this only when it logs a learner.csv row, so the hot path pays nothing for them."""
    if self._diagnostics is None or self._last_batch is None:
      return {}
    return self._diagnostics(self._state, self._last_batch)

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
