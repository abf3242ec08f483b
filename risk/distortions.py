"""Distortion functions ``g: [0, 1] -> [0, 1]`` of the CDF, and the weights they put on sorted values.

A distorted expectation of a return ``Z`` with CDF ``F`` is ``E_g[Z] = int z d(g(F(z)))``: for sorted samples
``z_(1) <= ... <= z_(N)`` it is ``sum_i w_i z_(i)`` with ``w_i = g(i/N) - g((i-1)/N)``; for a categorical distribution
it applies ``g`` to the cumulative probabilities. ``g`` is non-decreasing with ``g(0) = 0`` and ``g(1) = 1``; a concave
``g`` over-weights the low returns (risk-averse).

Parameters follow the IQN paper (Dabney et al., 2018), which distorts *sampled quantile levels*:
``E_beta[Z] = E_{tau ~ U[0,1]}[F^{-1}(beta(tau))]``. Substituting ``u = beta(tau)`` shows that this is the CDF distortion
``g = beta^{-1}``, which is what each function below returns (its docstring gives both forms).
"""
import functools

import jax
import jax.numpy as jnp
from jax.scipy.stats import norm

_EPS = 1e-6


def identity(u):
  """Risk-neutral: ``g(u) = u`` (the mean)."""
  return u


def cvar(u, alpha):
  """CVaR_alpha, the mean of the lowest ``alpha`` fraction: ``g(u) = min(u / alpha, 1)``; IQN ``beta(tau) = alpha tau``.

  On N sorted samples the weights are ``1 / (alpha N)`` on the first ``floor(alpha N)`` samples and the remaining
  fraction on the boundary sample, so N need not be a multiple of ``1 / alpha``. ``alpha = 1`` is the mean.
  """
  return jnp.minimum(u / alpha, 1.0)


def var(u, alpha):
  """VaR_alpha, the lower alpha-quantile ``inf{z : F(z) >= alpha}``: the step ``g(u) = 1[u >= alpha]``.

  On N sorted samples all weight goes to ``z_(ceil(alpha N))``. As a step function it passes no gradient to the
  probabilities of a categorical distribution, only to the values (atoms or samples) it selects.
  """
  # A relative tolerance keeps i/N == alpha (0.3 == 3/10 in floating point) on the right side of the step.
  return (u >= alpha * (1.0 - 1e-5)).astype(jnp.result_type(u, jnp.float32))


def _interior(u, fn):
  """Applies ``fn`` on (0, 1) and pins ``g(0) = 0``, ``g(1) = 1`` with gradients that stay finite at the ends."""
  inside = (u > 0.0) & (u < 1.0)
  safe = jnp.clip(jnp.where(inside, u, 0.5), _EPS, 1.0 - _EPS)
  return jnp.where(inside, fn(safe), jnp.where(u >= 1.0, 1.0, 0.0).astype(safe.dtype))


def wang(u, eta):
  """Wang(eta): ``g(u) = Phi(Phi^{-1}(u) - eta)``; IQN ``beta(tau) = Phi(Phi^{-1}(tau) + eta)``.

  ``eta < 0`` is risk-averse (shifts weight to the low returns), ``eta > 0`` risk-seeking, ``eta = 0`` neutral.
  """
  return _interior(u, lambda x: norm.cdf(norm.ppf(x) - eta))


def pow_(u, eta):
  """Pow(eta): ``g(u) = 1 - (1 - u)**(1 + |eta|)`` for ``eta < 0`` (risk-averse), ``g(u) = u**(1 + eta)`` for
  ``eta >= 0`` (risk-seeking). IQN: ``beta(tau) = 1 - (1 - tau)**(1 / (1 + |eta|))`` resp. ``tau**(1 / (1 + eta))``.
  ``eta`` may be a traced array (a risk level per example): both branches are computed and one is selected.
  """
  averse = 1.0 - jnp.power(jnp.clip(1.0 - u, 0.0, 1.0), 1.0 + jnp.abs(eta))
  seeking = jnp.power(jnp.clip(u, 0.0, 1.0), 1.0 + jnp.maximum(eta, 0.0))
  return jnp.where(eta < 0, averse, seeking)


def cpw_weighting(tau, eta):
  """The cumulative probability weighting of Tversky & Kahneman (1992):
  ``beta(tau) = tau**eta / (tau**eta + (1 - tau)**eta)**(1 / eta)``."""
  a = jnp.power(tau, eta)
  b = jnp.power(1.0 - tau, eta)
  return a / jnp.power(a + b, 1.0 / eta)


@functools.partial(jax.custom_jvp, nondiff_argnums=(1,))
def _cpw_inverse(u, eta):
  """``beta^{-1}(u)`` by bisection (beta is increasing on [0, 1] for eta >= 0.28); exact to float precision."""
  lo = jnp.zeros_like(u)
  hi = jnp.ones_like(u)

  def body(_, bounds):
    lo, hi = bounds
    mid = 0.5 * (lo + hi)
    below = cpw_weighting(mid, eta) < u
    return jnp.where(below, mid, lo), jnp.where(below, hi, mid)

  lo, hi = jax.lax.fori_loop(0, 40, body, (lo, hi))
  return 0.5 * (lo + hi)


@_cpw_inverse.defjvp
def _cpw_inverse_jvp(eta, primals, tangents):
  (u,), (du,) = primals, tangents
  tau = _cpw_inverse(u, eta)
  # d beta^{-1}(u) / du = 1 / beta'(tau); beta is elementwise, so a jvp with ones gives its derivative.
  _, dbeta = jax.jvp(lambda t: cpw_weighting(t, eta), (tau,), (jnp.ones_like(tau),))
  return tau, du / dbeta


def cpw(u, eta):
  """CPW(eta), IQN's cumulative probability weighting: ``beta`` = :func:`cpw_weighting`, ``g = beta^{-1}``.

  Valid for ``0.28 <= eta <= 1`` (below about 0.279 ``beta`` is not monotone); ``eta = 1`` is neutral and 0.71 is the
  usual value. It is neither uniformly risk-averse nor risk-seeking: its inverse-S shape puts *less* weight on both
  extreme tails than the mean does (IQN reports it as a mixed measure).
  """
  return _interior(u, lambda x: _cpw_inverse(x, eta))


# IQN's form of each distortion, ``beta = g^{-1}``: the level ``beta(tau)`` at which a sampled ``tau ~ U[0, 1]`` reads
# the quantile function, so that ``E_g[Z] = E_tau[F^{-1}(beta(tau))]`` (for a generator of the return law's quantile
# function this is a Monte-Carlo estimate with every sample in the part of the law the measure weighs). ``param`` may
# be a traced array (one level per example) for cvar, var, wang and pow; CPW's ``beta`` is :func:`cpw_weighting`.


def cvar_levels(tau, alpha):
  """CVaR_alpha: ``beta(tau) = alpha tau``, uniform on the lowest ``alpha`` of the levels."""
  return alpha * tau


def var_levels(tau, alpha):
  """VaR_alpha: every level at ``alpha`` (the step ``g`` has no inverse; its measure is the quantile at alpha)."""
  return jnp.zeros_like(tau) + alpha


def wang_levels(tau, eta):
  """Wang(eta): ``beta(tau) = Phi(Phi^{-1}(tau) + eta)``."""
  return norm.cdf(norm.ppf(tau) + eta)


def pow_levels(tau, eta):
  """Pow(eta): ``beta(tau) = 1 - (1 - tau)**(1 / (1 + |eta|))`` for ``eta < 0``, ``tau**(1 / (1 + eta))`` for
  ``eta >= 0``."""
  averse = 1.0 - jnp.power(jnp.clip(1.0 - tau, 0.0, 1.0), 1.0 / (1.0 + jnp.abs(eta)))
  seeking = jnp.power(jnp.clip(tau, 0.0, 1.0), 1.0 / (1.0 + jnp.maximum(eta, 0.0)))
  return jnp.where(eta < 0, averse, seeking)


def level_weights(n: int, g, dtype=jnp.float32):
  """Weights ``w_i = g(i/n) - g((i-1)/n)``, i = 1..n, that ``g`` puts on n sorted values: shape [n]."""
  u = jnp.arange(n + 1, dtype=dtype) / n
  gu = g(u)
  return gu[1:] - gu[:-1]


def categorical_weights(probs, g):
  """Weights ``g(C_k) - g(C_{k-1})`` on ascending atoms, ``C`` the cumulative probabilities: [..., K] -> [..., K]."""
  cum = jnp.cumsum(probs, axis=-1)
  cum = cum / cum[..., -1:]  # exactly 1 at the last atom
  prev = jnp.concatenate([jnp.zeros_like(cum[..., :1]), cum[..., :-1]], axis=-1)
  return g(cum) - g(prev)
