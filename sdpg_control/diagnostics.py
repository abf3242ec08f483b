"""Diagnostics of a risk-aware actor that say why it behaves as it does (logged to learner.csv at log time only)."""
import jax.numpy as jnp

from sdpg_control import saturation


def gradient_cosine(g_risk, g_mean, eps: float = 1e-12):
  """Mean over the batch of the cosine between the risk measure's and the mean's action gradients.

  g_risk, g_mean: [B, A] (d rho / d a and d E[Z] / d a at a = pi(o)) -> []. 1: the risk measure pushes the actor the
  way the mean does (it changes nothing); below 1 it asks for something else; near 0 or negative, the opposite.
  """
  dot = jnp.sum(g_risk * g_mean, axis=-1)
  norms = jnp.linalg.norm(g_risk, axis=-1) * jnp.linalg.norm(g_mean, axis=-1)
  return jnp.mean(dot / (norms + eps))


def actor_diagnostics(g_risk, g_mean, u) -> dict:
  """learner.csv's actor diagnostics of one batch: ``risk_mean_grad_cosine`` (:func:`gradient_cosine` of g_risk,
  g_mean [B, A]) and ``pre_tanh_p50`` / ``pre_tanh_p99`` (``saturation.pre_tanh_percentiles`` of the policy's
  pre-tanh output u [B, A])."""
  return {"risk_mean_grad_cosine": gradient_cosine(g_risk, g_mean), **saturation.pre_tanh_percentiles(u)}
