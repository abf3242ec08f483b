"""The one record of the data path and the shared type aliases.

Notation follows rlax: ``o_tm1, a_tm1, r_t, d_t, o_t``. A :class:`Transition` is written by the n-step adder, stored by
the replay buffer and read by the losses. ``reward`` is the n-step discounted sum and ``discount`` the *full* bootstrap
factor ``gamma**m * prod(env discounts)`` (``m <= n`` steps), so a loss forms ``r_t + d_t * Z(o_t, .)`` and never
multiplies by gamma again.
"""
from typing import Any, Mapping, NamedTuple

import numpy as np

Array = Any  # np.ndarray or jax.Array
PRNGKey = Any
Params = Any
NestedArray = Any
Metrics = Mapping[str, float]


class Transition(NamedTuple):
  """One n-step transition; leading batch axes are allowed on every field.

  observation: [..., O] float32, o_tm1.
  action: [..., A] float32, canonical a_tm1 in [-1, 1].
  reward: [...] float32, n-step discounted reward sum.
  discount: [...] float32, full bootstrap factor (0 at a true terminal).
  next_observation: [..., O] float32, o_t to bootstrap from.
  """
  observation: Array
  action: Array
  reward: Array
  discount: Array
  next_observation: Array

  @classmethod
  def zeros(cls, obs_dim: int, act_dim: int, leading=()) -> "Transition":
    lead = tuple(leading)
    return cls(
        observation=np.zeros(lead + (obs_dim,), np.float32),
        action=np.zeros(lead + (act_dim,), np.float32),
        reward=np.zeros(lead, np.float32),
        discount=np.zeros(lead, np.float32),
        next_observation=np.zeros(lead + (obs_dim,), np.float32),
    )
