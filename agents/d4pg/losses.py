"""D4PG losses: pure functions of arrays, one example at a time (batched with ``jax.vmap`` by ``make_losses``)."""
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import rlax

from agents.d4pg.config import D4PGConfig
from agents.d4pg.networks import D4PGNetworks
from risk import RiskMeasure
from sdpg_control import conditioning, saturation, types


def categorical_critic_loss(logits_tm1, r_t, d_t, logits_t, atoms):
  """Cross-entropy between ``softmax(logits_tm1)`` and the target ``r_t + d_t * z_t`` projected onto ``atoms``.

  logits_tm1, logits_t: [K]; r_t, d_t: []; atoms: [K]. ``d_t`` is the full bootstrap factor (gamma**n included).
  The projection is rlax's L2 (Cramer) projection, the one of C51 and D4PG.
  """
  return rlax.categorical_td_learning(atoms, logits_tm1, r_t, d_t, atoms, logits_t)


def pessimistic_probs(probs):
  """probs[C, K] of C distributions on one ascending support -> probs[K] of the distribution whose CDF is their
  pointwise maximum: its quantile function is the pointwise minimum of theirs (clipped double Q, per quantile)."""
  cdf = jnp.max(jnp.cumsum(probs, axis=-1), axis=0)
  return jnp.diff(cdf, prepend=0.0)


def categorical_twin_critic_loss(logits_tm1, r_t, d_t, logits_t, atoms):
  """The cross-entropy of each of C online critics against one target: ``r_t + d_t * z_t`` with ``z_t`` drawn from
  ``pessimistic_probs`` of the C target critics, projected onto ``atoms`` (rlax's L2 projection), summed over critics.

  logits_tm1, logits_t: [C, K]; r_t, d_t: []; atoms: [K]. The shift by ``r_t`` and scaling by ``d_t >= 0`` are
  monotone, so the pessimistic distribution can be taken before them.
  """
  target = rlax.categorical_l2_project(r_t + d_t * atoms, pessimistic_probs(jax.nn.softmax(logits_t)), atoms)
  return jnp.sum(jax.vmap(rlax.categorical_cross_entropy, in_axes=(None, 0))(jax.lax.stop_gradient(target),
                                                                              logits_tm1))


def clipped_target_mass(r_t, d_t, p_t, atoms):
  """Fraction of the target's probability mass ``p_t`` [K] that falls below / above the support before projection:
  ([], [])."""
  z = r_t + d_t * atoms
  return jnp.sum(p_t * (z < atoms[0])), jnp.sum(p_t * (z > atoms[-1]))


def dpg_loss(a_t, dqda_t, dqda_clipping):
  """Deterministic policy gradient loss of one example, summed over action dimensions: a_t, dqda_t [A] -> [].

  Its gradient with respect to ``a_t`` is ``-dqda_t`` (clipped to L2 norm ``dqda_clipping`` when not None).
  """
  return jnp.sum(rlax.dpg_loss(a_t, dqda_t, dqda_clipping))


class D4PGLosses(NamedTuple):
  critic: Callable   # (critic_params, target_critic_params, target_policy_params, batch) -> (loss, aux)
  actor: Callable    # (policy_params, critic_params, o_tm1 [B, O]) -> (loss, aux)
  action_gradients: Callable  # (policy_params, critic_params, o_tm1 [B, O]) -> (d rho / da, d E[Z] / da), [B, A] each


def make_losses(networks: D4PGNetworks, config: D4PGConfig, risk_measure: RiskMeasure) -> D4PGLosses:
  """Batched losses that close over the networks, the support and the actor's risk measure."""
  atoms = networks.atoms

  def critic(critic_params, target_critic_params, target_policy_params, batch: types.Transition):
    a_t = networks.policy_apply(target_policy_params, batch.next_observation)
    logits_t = jax.lax.stop_gradient(networks.critic_heads(target_critic_params, batch.next_observation, a_t))
    logits_tm1 = networks.critic_heads(critic_params, batch.observation, batch.action)   # [B, C, K]
    if config.num_critics == 1:
      losses = jax.vmap(categorical_critic_loss, in_axes=(0, 0, 0, 0, None))(
          logits_tm1[:, 0], batch.reward, batch.discount, logits_t[:, 0], atoms)
      p_t = jax.nn.softmax(logits_t[:, 0])
    else:
      losses = jax.vmap(categorical_twin_critic_loss, in_axes=(0, 0, 0, 0, None))(
          logits_tm1, batch.reward, batch.discount, logits_t, atoms)
      p_t = jax.vmap(pessimistic_probs)(jax.nn.softmax(logits_t))
    low, high = jax.vmap(clipped_target_mass, in_axes=(0, 0, 0, None))(batch.reward, batch.discount, p_t, atoms)
    return jnp.mean(losses), {"clipped_low": jnp.mean(low), "clipped_high": jnp.mean(high)}

  def q_risk(critic_params, o, a):
    """The risk-measured value of one (o [O], a [A]), and its mean as the auxiliary output."""
    probs = jax.nn.softmax(networks.critic_apply(critic_params, o, a))
    return conditioning.risk_of_categorical(risk_measure, probs, atoms, o), jnp.sum(probs * atoms)

  def actor(policy_params, critic_params, o_tm1):
    u = networks.policy_pre_tanh(policy_params, o_tm1)
    a = jnp.tanh(u)
    # The critic is read at a stop-gradiented action: the DPG loss stops the gradient through dqda anyway, but
    # autodiff still ran its second-order terms (rlax picks its stop-gradiented target with a lax.select): the same
    # gradient (tests/test_recipe_fixes.py) in 0.90x the update's time (docs/throughput.md).
    (q, q_mean), dqda = jax.vmap(jax.value_and_grad(q_risk, argnums=2, has_aux=True), in_axes=(None, 0, 0))(
        critic_params, o_tm1, jax.lax.stop_gradient(a))
    losses = jax.vmap(dpg_loss, in_axes=(0, 0, None))(a, dqda, config.dqda_clipping)
    if config.pre_tanh_penalty > 0.0:
      losses = losses + config.pre_tanh_penalty * saturation.pre_tanh_penalty(u, config.pre_tanh_bound)
    return jnp.mean(losses), {"q_risk": jnp.mean(q), "q_mean": jnp.mean(q_mean),
                              "actions_at_bound": saturation.actions_at_bound(jax.lax.stop_gradient(u))}

  def action_gradients(policy_params, critic_params, o_tm1):
    a = networks.policy_apply(policy_params, o_tm1)
    risk_grad = jax.vmap(jax.grad(lambda o, a: q_risk(critic_params, o, a)[0], argnums=1))(o_tm1, a)
    mean_grad = jax.vmap(jax.grad(lambda o, a: q_risk(critic_params, o, a)[1], argnums=1))(o_tm1, a)
    return risk_grad, mean_grad

  return D4PGLosses(critic=critic, actor=actor, action_gradients=action_gradients)
