"""SDPG losses: pure functions of arrays, one example at a time, batched with ``jax.vmap`` by ``make_losses``."""
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import rlax

from agents.sdpg.config import SDPGConfig
from agents.sdpg.networks import SDPGNetworks, sample_noise
from risk import RiskMeasure
from sdpg_control import types


def tau_hat(n: int):
  """Quantile midpoints ``tau_hat_i = (2i - 1) / (2n)``, i = 1..n: [n]."""
  return (2.0 * jnp.arange(1, n + 1) - 1.0) / (2.0 * n)


def sample_quantile_huber_loss(z_tm1, z_target, huber_threshold: float = 1.0):
  """Equation 12 of the SDPG paper for one transition: z_tm1 [n] generated (any order), z_target [m] -> [].

  ``(1 / (n m)) sum_i sum_j |tau_hat_i - 1{u_ij < 0}| L_zeta(u_ij)``, ``u_ij = z_target_j - z_(i)``, where ``z_(i)`` is
  the i-th *smallest* generated sample (the sort is differentiable: each sample gets the gradient of its rank) and
  ``L_zeta`` the Huber loss. ``rlax.quantile_regression_loss`` sums over i and averages over j, i.e. it is ``n``
  times this; we divide by n to match the paper's ``1/n^2`` (with Adam the scale changes little, but the paper's
  convention makes the loss comparable across n). Targets get no gradient.
  """
  n = z_tm1.shape[-1]
  z_sorted = jnp.sort(z_tm1)
  return rlax.quantile_regression_loss(z_sorted, tau_hat(n), jax.lax.stop_gradient(z_target),
                                       huber_param=huber_threshold) / n


class SDPGLosses(NamedTuple):
  critic: Callable   # (critic_params, target_critic_params, target_policy_params, batch, key) -> (loss, aux)
  actor: Callable    # (policy_params, critic_params, o_tm1 [B, O], key) -> (loss, aux)


def make_losses(networks: SDPGNetworks, config: SDPGConfig, risk_measure: RiskMeasure) -> SDPGLosses:
  """Batched losses closing over the networks, the sample count and the actor's risk measure."""
  n, d = config.num_samples, networks.noise_dim

  def critic(critic_params, target_critic_params, target_policy_params, batch: types.Transition, key):
    key_tm1, key_t = jax.random.split(key)
    batch_size = batch.reward.shape[0]
    a_t = networks.policy_apply(target_policy_params, batch.next_observation)
    z_t = networks.critic_apply(target_critic_params, batch.next_observation, a_t,
                                sample_noise(key_t, batch_size, n, d))                      # [B, n]
    target = batch.reward[:, None] + batch.discount[:, None] * z_t                          # Bellman samples
    z_tm1 = networks.critic_apply(critic_params, batch.observation, batch.action,
                                  sample_noise(key_tm1, batch_size, n, d))                  # [B, n]
    losses = jax.vmap(sample_quantile_huber_loss, in_axes=(0, 0, None))(z_tm1, target, config.huber_threshold)
    return jnp.mean(losses), {"z_mean": jnp.mean(z_tm1), "z_std": jnp.mean(jnp.std(z_tm1, axis=-1)),
                              "target_mean": jnp.mean(target)}

  def actor(policy_params, critic_params, o_tm1, key):
    """-rho(G(q | o, pi(o))): its gradient is the DPG  grad_theta pi(o) . grad_a rho(z(a)) at a = pi(o)."""
    a = networks.policy_apply(policy_params, o_tm1)
    z = networks.critic_apply(critic_params, o_tm1, a, sample_noise(key, o_tm1.shape[0], n, d))
    q_risk = risk_measure.from_samples(z)
    return -jnp.mean(q_risk), {"q_risk": jnp.mean(q_risk), "q_mean": jnp.mean(z)}

  return SDPGLosses(critic=critic, actor=actor)
