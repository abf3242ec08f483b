"""Keeping a tanh policy out of irreversible saturation: a penalty on the pre-tanh output, and its metrics.

A deterministic policy ``a = tanh(u)`` whose pre-activation ``u`` drifts past about 9 outputs exactly +-1 in float32,
where ``1 - tanh(u)**2`` is exactly 0: no actor gradient reaches it again, whatever the critic learns. The penalty
``c * sum_a relu(|u_a| - bound)**2`` (mean over the batch) holds ``|u|`` near ``bound`` (tanh(3) = 0.995), where the
gradient is small but not zero (``1 - tanh(3)**2 = 0.0099``), so a critic that changes its mind can pull the action
back. Inside ``[-bound, bound]`` the penalty is exactly zero and changes nothing.
"""
import jax.numpy as jnp


def pre_tanh_penalty(u, bound: float):
  """``sum_a relu(|u_a| - bound)**2`` of each row: u [..., A] -> [...]."""
  excess = jnp.maximum(jnp.abs(u) - bound, 0.0)
  return jnp.sum(excess * excess, axis=-1)


def actions_at_bound(u):
  """The share of components of u [B, A] whose float32 tanh is exactly +-1 (a dead gradient): []."""
  return jnp.mean(jnp.abs(jnp.tanh(u)) == 1.0)


def pre_tanh_percentiles(u) -> dict:
  """``pre_tanh_p50`` / ``pre_tanh_p99``: percentiles of ``|u|`` over all components of u [B, A].

  A sort of B x A values: 0.8-2 ms of a 17-19 ms update on XLA CPU (benchmarks/profile_update.py, the recipe), so
  the learners compute it in their log-time diagnostics, not in every update."""
  p50, p99 = jnp.percentile(jnp.abs(u).reshape(-1), jnp.array([50.0, 99.0]))
  return {"pre_tanh_p50": p50, "pre_tanh_p99": p99}
