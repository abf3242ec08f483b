"""Risk measures of a return distribution, higher is better, over the last axis, in three entry points.

* samples ``z[..., N]`` in any order (sorted internally; the gradient flows through the sort to each sample);
* quantile values ``q[..., N]`` at the levels ``tau_hat_i = (2i - 1) / (2N)``, taken in the given (level) order;
* a categorical distribution ``probs[..., K]`` on ascending ``atoms[K]`` (the gradient flows to ``probs``).

Samples and quantiles both stand for N equally likely values: the distorted expectations weight the i-th smallest by
``g(i/N) - g((i-1)/N)`` and the moment measures use the equal-weight mean and population variance.
"""
import jax
import jax.numpy as jnp

from risk import distortions


# --- distorted expectations -------------------------------------------------------------------------------------

def as_float(x):
  """``x`` as a floating jnp array (integers become float32)."""
  x = jnp.asarray(x)
  return x if jnp.issubdtype(x.dtype, jnp.floating) else x.astype(jnp.float32)


# Up to this many samples, ranks are counted (O(N^2), fused, ~4x faster than a sort on XLA CPU at N = 51);
# beyond it the samples are sorted (O(N log N)).
RANK_BY_COUNTING_MAX = 128


def sample_ranks(z):
  """0-based rank of each sample along the last axis, ties broken by position: ``sort(z)[..., rank] == z``."""
  n = z.shape[-1]
  below = z[..., None, :] < z[..., :, None]
  index = jnp.arange(n)
  tie_before = (z[..., None, :] == z[..., :, None]) & (index[None, :] < index[:, None])
  return jnp.sum(below | tie_before, axis=-1)


def sort_samples(z):
  """``jnp.sort(z, axis=-1)`` without XLA's comparator sort up to ``RANK_BY_COUNTING_MAX`` samples: [..., N] -> [..., N].

  Each sample is written to its rank (:func:`sample_ranks`, a permutation: ties broken by position), so every output
  is one of the inputs, unchanged, and the gradient of an output flows to the sample that holds that rank (SDPG's
  twin target: its update 0.94x the time with the sort, docs/throughput.md). A row with a NaN comes back all NaN
  (its comparisons are false, so its ranks are no permutation).
  """
  n = z.shape[-1]
  if n > RANK_BY_COUNTING_MAX:
    return jnp.sort(z, axis=-1)
  rows, ranks = z.reshape(-1, n), sample_ranks(z).reshape(-1, n)
  placed = jax.vmap(lambda r, x: jnp.zeros_like(x).at[r].set(x, unique_indices=True))(ranks, rows).reshape(z.shape)
  return jnp.where(jnp.any(jnp.isnan(z), axis=-1, keepdims=True), jnp.nan, placed)


def distorted_from_samples(z, g):
  """``sum_i (g(i/N) - g((i-1)/N)) z_(i)`` over sorted samples: [..., N] -> [...].

  The gradient with respect to each sample is the weight of its rank (the derivative through the sort permutation).
  """
  z = as_float(z)
  n = z.shape[-1]
  w = distortions.level_weights(n, g, dtype=z.dtype)
  if n <= RANK_BY_COUNTING_MAX:
    return jnp.sum(w[jax.lax.stop_gradient(sample_ranks(z))] * z, axis=-1)
  return jnp.sum(jnp.sort(z, axis=-1) * w, axis=-1)


def distorted_from_quantiles(q, g):
  """As :func:`distorted_from_samples` but without the sort: ``q`` is already in level order."""
  q = as_float(q)
  w = distortions.level_weights(q.shape[-1], g, dtype=q.dtype)
  return jnp.sum(q * w, axis=-1)


def distorted_from_categorical(probs, atoms, g):
  """``sum_k (g(C_k) - g(C_{k-1})) atoms_k``: probs [..., K], atoms [K] ascending -> [...]."""
  return jnp.sum(distortions.categorical_weights(probs, g) * atoms, axis=-1)


# --- moments ----------------------------------------------------------------------------------------------------

def _safe_sqrt(x):
  """sqrt with a zero (not infinite) gradient at 0."""
  positive = x > 0
  return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


def _weights(values, probs=None):
  if probs is None:
    return jnp.full(values.shape[-1:], 1.0 / values.shape[-1], values.dtype)
  return probs


def mean(values, probs=None):
  """``E[Z]`` of equally likely values [..., N] (or atoms [K] with ``probs`` [..., K])."""
  return jnp.sum(_weights(values, probs) * values, axis=-1)


def variance(values, probs=None):
  """Population variance ``E[(Z - E Z)^2]``."""
  p = _weights(values, probs)
  m = jnp.sum(p * values, axis=-1, keepdims=True)
  return jnp.sum(p * jnp.square(values - m), axis=-1)


def semideviation(values, probs=None):
  """Downside semi-deviation ``sqrt(E[min(Z - E Z, 0)^2])``."""
  p = _weights(values, probs)
  m = jnp.sum(p * values, axis=-1, keepdims=True)
  return _safe_sqrt(jnp.sum(p * jnp.square(jnp.minimum(values - m, 0.0)), axis=-1))


def mean_std(values, lam, probs=None):
  """``E[Z] - lambda * std(Z)``."""
  return mean(values, probs) - lam * _safe_sqrt(variance(values, probs))


def mean_variance(values, lam, probs=None):
  """``E[Z] - lambda * Var(Z)``."""
  return mean(values, probs) - lam * variance(values, probs)


def mean_semideviation(values, lam, probs=None):
  """``E[Z] - lambda * sqrt(E[min(Z - E Z, 0)^2])``."""
  return mean(values, probs) - lam * semideviation(values, probs)


def entropic(values, beta, probs=None):
  """Entropic risk ``-(1/beta) log E[exp(-beta Z)]``, beta > 0, computed with logsumexp (no overflow)."""
  if probs is None:
    n = values.shape[-1]
    return -(jax.nn.logsumexp(-beta * values, axis=-1) - jnp.log(n)) / beta
  return -jax.nn.logsumexp(-beta * values, axis=-1, b=probs) / beta


# --- the sample-based functions by name (the RiskMeasure object in risk.spec offers all three entry points) -------

def neutral(z):
  """The mean of samples z[..., N]."""
  return jnp.mean(z, axis=-1)


def cvar(z, alpha):
  """CVaR_alpha of samples: the mean of the lowest alpha fraction, ``(1/alpha) int_0^alpha F^{-1}(u) du``."""
  return distorted_from_samples(z, lambda u: distortions.cvar(u, alpha))


def value_at_risk(z, alpha):
  """VaR_alpha of samples: ``z_(ceil(alpha N))``, the lower alpha-quantile."""
  return distorted_from_samples(z, lambda u: distortions.var(u, alpha))


def wang(z, eta):
  """Wang(eta) distorted expectation of samples; eta < 0 risk-averse."""
  return distorted_from_samples(z, lambda u: distortions.wang(u, eta))


def pow_(z, eta):
  """Pow(eta) distorted expectation of samples; eta < 0 risk-averse."""
  return distorted_from_samples(z, lambda u: distortions.pow_(u, eta))


def cpw(z, eta):
  """CPW(eta) distorted expectation of samples; 0.28 <= eta <= 1."""
  return distorted_from_samples(z, lambda u: distortions.cpw(u, eta))
