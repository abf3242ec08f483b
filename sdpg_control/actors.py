"""A feed-forward actor around a pure, jitted policy ``(params, key, observation) -> action``."""
from typing import Callable, Optional

import dm_env
import jax
import numpy as np

from sdpg_control import core
from sdpg_control.replay import NStepAdder

Policy = Callable  # (params, key, observation [O]) -> canonical action [A]


class FeedForwardActor(core.Actor):
  """Acts with ``policy`` and the latest ``"policy"`` variables of ``variable_source``; feeds ``adder`` if given.

  The policy is jitted once here, together with the split of the PRNG key on every action, and both key and params can be saved so a
  resumed run acts exactly as the uninterrupted one would. An evaluation actor is built with ``adder=None``.
  """

  def __init__(self, policy: Policy, variable_source: core.VariableSource, seed: int,
               adder: Optional[NStepAdder] = None):
    def step(params, key, observation):
      key, subkey = jax.random.split(key)
      return policy(params, subkey, observation), key

    self._step = jax.jit(step)  # the key split and the policy in one dispatch: the acting step is a hot path
    self._source = variable_source
    self._adder = adder
    self._key = jax.random.PRNGKey(seed)

  def select_action(self, observation: np.ndarray) -> np.ndarray:
    params = self._source.get_variables(["policy"])[0]
    action, self._key = self._step(params, self._key, observation)
    return np.asarray(action)

  def observe_first(self, timestep: dm_env.TimeStep) -> None:
    if self._adder is not None:
      self._adder.add_first(timestep)

  def observe(self, action: np.ndarray, next_timestep: dm_env.TimeStep) -> None:
    if self._adder is not None:
      self._adder.add(action, next_timestep)

  def save(self) -> dict:
    return {"key": np.asarray(self._key)}

  def restore(self, state: dict) -> None:
    self._key = jax.numpy.asarray(state["key"], dtype=jax.numpy.uint32)
