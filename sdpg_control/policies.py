"""Deterministic policies made into behaviour and evaluation policies ``(params, key, observation) -> action``."""
from typing import Callable

import jax
import jax.numpy as jnp


def behaviour_policy(apply_fn: Callable, sigma: float) -> Callable:
  """``clip(pi(o) + sigma * N(0, I), -1, 1)``: Gaussian exploration on the canonical action (D4PG, SDPG)."""

  def policy(params, key, observation):
    action = apply_fn(params, observation)
    return jnp.clip(action + sigma * jax.random.normal(key, action.shape, action.dtype), -1.0, 1.0)

  return policy


def evaluation_policy(apply_fn: Callable) -> Callable:
  """``pi(o)``: the deterministic policy; the key is ignored."""

  def policy(params, key, observation):
    del key
    return apply_fn(params, observation)

  return policy
