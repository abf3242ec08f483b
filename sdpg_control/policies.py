"""Deterministic policies made into behaviour and evaluation policies ``(params, key, observation) -> action``."""
from typing import Callable

import jax


def behaviour_policy(apply_fn: Callable, sigma: float) -> Callable:
  """``pi(o) + sigma * N(0, I)``: Gaussian exploration on the canonical action (D4PG, SDPG).

  The action is *not* clipped here: the environment's ``CanonicalAction`` wrapper clips it to [-1, 1], and replay
  stores the unclipped action (as Acme), so the critic sees that pushing past the bound changes nothing.
  """

  def policy(params, key, observation):
    action = apply_fn(params, observation)
    return action + sigma * jax.random.normal(key, action.shape, action.dtype)

  return policy


def evaluation_policy(apply_fn: Callable) -> Callable:
  """``pi(o)``: the deterministic policy; the key is ignored."""

  def policy(params, key, observation):
    del key
    return apply_fn(params, observation)

  return policy
