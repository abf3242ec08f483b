"""SDPG losses: pure functions of arrays, one example at a time, batched with ``jax.vmap`` by ``make_losses``."""
import functools
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import rlax

from agents.sdpg.config import SDPGConfig
from agents.sdpg.networks import SDPGNetworks
from risk import RiskMeasure, measures
from sdpg_control import conditioning, saturation, types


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


def _quantile_huber_at_levels(z_tm1, tau, z_target, huber_threshold):
  """The loss [B] and its gradient d loss_b / d z_tm1 [B, n] at levels tau [B, n], in one pass over the pairs."""
  n = z_tm1.shape[-1]
  u = z_target[:, None, :] - z_tm1[:, :, None]                              # [B, n, m]
  weight = jnp.where(u < 0.0, 1.0 - tau[..., None], tau[..., None])         # |tau - 1{u < 0}|
  abs_u = jnp.abs(u)
  huber = jnp.where(abs_u <= huber_threshold, 0.5 * u * u, huber_threshold * (abs_u - 0.5 * huber_threshold))
  loss = jnp.mean(jnp.mean(weight * huber, axis=-1), axis=-1)               # [B]
  grad = -jnp.mean(weight * jnp.clip(u, -huber_threshold, huber_threshold), axis=-1) / n  # d loss_b / d z_tm1
  return loss, grad


def _quantile_huber_value_and_grad(z_tm1, z_target, huber_threshold):
  n = z_tm1.shape[-1]
  tau = (2.0 * jax.lax.stop_gradient(measures.sample_ranks(z_tm1)) + 1.0) / (2.0 * n)  # tau_hat of each sample's rank
  return _quantile_huber_at_levels(z_tm1, tau, z_target, huber_threshold)


@functools.partial(jax.custom_vjp, nondiff_argnums=(2,))
def quantile_huber_loss(z_tm1, z_target, huber_threshold: float = 1.0):
  """Batched :func:`sample_quantile_huber_loss`: z_tm1 [B, n], z_target [B, m] -> [B], without a sort.

  Each generated sample gets the ``tau_hat`` of its rank (``risk.measures.sample_ranks``, a fused O(n^2) count that
  is 4x faster than a sort on XLA CPU at n = 51), which is what sorting does; the loss
  and its gradient are computed in one fused pass over the [B, n, m] pairs (the gradient of the Huber term is
  ``clip(u, -zeta, zeta)``). Targets get no gradient. Equal to the rlax-based reference (tested).
  """
  return _quantile_huber_value_and_grad(z_tm1, z_target, huber_threshold)[0]


def _qh_bwd(huber_threshold, grad, g):
  del huber_threshold
  return g[:, None] * grad, None


quantile_huber_loss.defvjp(_quantile_huber_value_and_grad, _qh_bwd)  # forward: (loss, grad as residual)


def noise_levels(q):
  """q [B, n, 1] scalar generator noise -> each sample's own level tau = Phi(q) [B, n] (``quantile_levels="noise"``)."""
  return jax.scipy.special.ndtr(q[..., 0])


@functools.partial(jax.custom_vjp, nondiff_argnums=(3,))
def quantile_huber_loss_at_levels(z_tm1, tau, z_target, huber_threshold: float = 1.0):
  """The quantile Huber loss with each generated sample at its own level: z_tm1 [B, n], tau [B, n] in (0, 1),
  z_target [B, m] -> [B], ``(1 / (n m)) sum_i sum_j |tau_i - 1{u_ij < 0}| L_zeta(u_ij)``, ``u_ij = z_target_j -
  z_tm1_i`` (IQN's loss, Dabney et al. 2018, at the paper's 1/(n m) scale). With tau = Phi(q) of each sample's noise
  its minimiser is the return law's quantile function ``G(q) = F^-1(Phi(q))``. Neither tau nor the targets get a
  gradient. Equal to ``rlax.quantile_regression_loss`` / n (tested)."""
  return _quantile_huber_at_levels(z_tm1, jax.lax.stop_gradient(tau), z_target, huber_threshold)[0]


def _qhl_fwd(z_tm1, tau, z_target, huber_threshold):
  return _quantile_huber_at_levels(z_tm1, jax.lax.stop_gradient(tau), z_target, huber_threshold)


def _qhl_bwd(huber_threshold, grad, g):
  del huber_threshold
  return g[:, None] * grad, None, None


quantile_huber_loss_at_levels.defvjp(_qhl_fwd, _qhl_bwd)


def smoothed_target_action(a_t, eps_t, sigma: float, noise_clip: float):
  """TD3's target policy smoothing: ``clip(a_t + clip(sigma eps_t, -c, c), -1, 1)``; a_t, eps_t [..., A]."""
  return jnp.clip(a_t + jnp.clip(sigma * eps_t, -noise_clip, noise_clip), -1.0, 1.0)


def split_generators(z, num_critics: int):
  """z [B, K n] -> [K, B, n]: each generator's samples."""
  return jnp.moveaxis(z.reshape(z.shape[:-1] + (num_critics, -1)), -2, 0)


def clipped_target_samples(z_t, num_critics: int, drop: int = 0):
  """The target samples of K generators, z_t [B, K n] (side by side).

  ``drop = 0``: clipped double Q for sample critics, [B, n], the elementwise minimum over the generators of their
  sorted samples (for each rank i, the smallest of the K i-th smallest samples: the quantile function of the
  pessimistic generator at every level); K = 1 returns z_t unchanged. ``drop = d > 0``: TQC's truncated mixture,
  [B, K (n - d)], the K n samples pooled and sorted, the K d largest dropped."""
  if drop > 0:
    n = z_t.shape[-1] // num_critics
    return measures.sort_samples(z_t)[..., :num_critics * (n - drop)]
  if num_critics == 1:
    return z_t
  return jnp.min(measures.sort_samples(split_generators(z_t, num_critics)), axis=0)


class SDPGLosses(NamedTuple):
  critic: Callable   # (critic_params, target_critic_params, target_policy_params, batch, q_tm1, q_t, eps_t) -> (loss, aux)
  actor: Callable    # (policy_params, critic_params, o_tm1 [B, O], q [B, n, d]) -> (loss, aux)
  action_gradients: Callable  # (policy_params, critic_params, o_tm1, q) -> (d rho / da, d mean / da), [B, A] each


def actor_critic(networks: SDPGNetworks, config: SDPGConfig) -> Callable:
  """The samples the actor's objective reads, ``(params, o [B, O], a [B, A], q [B, n, d]) -> z``: every generator's
  [B, K n] (``actor_generators="all"``) or generator 0's [B, n] (``"first"``)."""
  return networks.critic_first_apply if config.actor_generators == "first" else networks.critic_apply


LEVEL_CLIP = 1e-6   # distorted levels are kept in [1e-6, 1 - 1e-6] before Phi^-1 (|q'| <= 4.75)


def distorted_noise(risk_measure, q, o):
  """q [B, n, 1] standard-normal noise -> q' = Phi^-1(beta(Phi(q))) [B, n, 1], the noise at IQN's distorted levels of
  the measure (each row at its own level for a conditioned actor, read from o [B, O + 1])."""
  tau = conditioning.sampled_levels_of(risk_measure, noise_levels(q), o)
  return jax.scipy.special.ndtri(jnp.clip(tau, LEVEL_CLIP, 1.0 - LEVEL_CLIP))[..., None]


def actor_objective(critic_apply, risk_measure, actor_levels: str):
  """``(critic_params, o [B, O], a [B, A], q [B, n, d]) -> (rho [B], aux)``: the actor's risk estimate per
  transition and, as an aux output, the mean of the samples read (``actor_levels="distorted"``: at the distorted
  noise, so the mean of those samples is rho's estimate itself)."""
  def objective(critic_params, o, a, q):
    if actor_levels == "distorted":
      z = critic_apply(critic_params, o, a, distorted_noise(risk_measure, q, o))
      rho = jnp.mean(z, axis=-1)
    else:
      z = critic_apply(critic_params, o, a, q)
      rho = conditioning.risk_of_samples(risk_measure, z, o)
    return rho, jnp.mean(z)
  return objective


def make_losses(networks: SDPGNetworks, config: SDPGConfig, risk_measure: RiskMeasure) -> SDPGLosses:
  """Batched losses closing over the networks, the sample count and the actor's risk measure."""
  actor_apply = actor_critic(networks, config)
  if config.actor_levels == "distorted" and not risk_measure.has_sampled_levels:
    raise ValueError(f"actor_levels='distorted' needs a distorted expectation as the risk measure (neutral, cvar, var, "
                     f"wang, pow, cpw), got {risk_measure}; use actor_levels='samples' for it")
  objective = actor_objective(actor_apply, risk_measure, config.actor_levels)

  def critic(critic_params, target_critic_params, target_policy_params, batch: types.Transition, q_tm1, q_t,
             eps_t=None):
    """q_tm1, q_t [B, n, d]: independent generator noise for the online samples and the target samples (the same
    for each of the K generators); eps_t [B, A] (or None): standard-normal target policy smoothing noise, scaled by
    ``target_policy_noise``."""
    a_t = networks.policy_apply(target_policy_params, batch.next_observation)
    if eps_t is not None:
      a_t = smoothed_target_action(a_t, eps_t, config.target_policy_noise, config.target_noise_clip)
    z_t = networks.critic_apply(target_critic_params, batch.next_observation, a_t, q_t)  # [B, K n]
    z_t = clipped_target_samples(z_t, config.num_critics, config.target_drop)  # [B, n] or [B, K (n - d)]
    target = jax.lax.stop_gradient(batch.reward[:, None] + batch.discount[:, None] * z_t)  # Bellman samples
    z_tm1 = networks.critic_apply(critic_params, batch.observation, batch.action, q_tm1)  # [B, K n]
    if config.quantile_levels == "noise":
      tau = noise_levels(q_tm1)                                                # [B, n], the same for every generator
      loss_fn = lambda z: quantile_huber_loss_at_levels(z, tau, target, config.huber_threshold)
    else:
      loss_fn = lambda z: quantile_huber_loss(z, target, config.huber_threshold)
    if config.num_critics == 1:
      losses = loss_fn(z_tm1)
    else:  # every generator regresses on the same clipped target; their losses add
      losses = sum(loss_fn(z_k) for z_k in split_generators(z_tm1, config.num_critics))
    return jnp.mean(losses), {"z_mean": jnp.mean(z_tm1), "z_std": jnp.mean(jnp.std(z_tm1, axis=-1)),
                              "target_mean": jnp.mean(target)}

  def actor(policy_params, critic_params, o_tm1, q):
    """-rho(G(q | o, pi(o))): its gradient is the DPG  grad_theta pi(o) . grad_a rho(z(a)) at a = pi(o)."""
    u = networks.policy_pre_tanh(policy_params, o_tm1)
    a = jnp.tanh(u)
    if config.dqda_clipping is None:
      q_risk, q_mean = objective(critic_params, o_tm1, a, q)
      losses = -q_risk
    else:
      # The same gradient through rlax's DPG loss, with each transition's d rho / d a clipped to an L2 norm first.
      # The critic is read at a stop-gradiented action: the DPG loss stops the gradient through dqda anyway, but
      # autodiff still ran the outer backward through the inner one (the generator heads' backward loops again).
      q_risk, vjp, q_mean = jax.vjp(lambda a: objective(critic_params, o_tm1, a, q), jax.lax.stop_gradient(a),
                                    has_aux=True)
      dqda = vjp(jnp.ones_like(q_risk))[0]                                   # [B, A]: rows are independent
      losses = jnp.sum(jax.vmap(rlax.dpg_loss, in_axes=(0, 0, None))(a, dqda, config.dqda_clipping), axis=-1)
    if config.pre_tanh_penalty > 0.0:
      losses = losses + config.pre_tanh_penalty * saturation.pre_tanh_penalty(u, config.pre_tanh_bound)
    return jnp.mean(losses), {"q_risk": jnp.mean(q_risk), "q_mean": q_mean,
                              "actions_at_bound": saturation.actions_at_bound(jax.lax.stop_gradient(u))}

  def action_gradients(policy_params, critic_params, o_tm1, q):
    a = networks.policy_apply(policy_params, o_tm1)
    z_of = lambda a: actor_apply(critic_params, o_tm1, a, q)                        # [B, n]; rows independent
    risk_grad = jax.grad(lambda a: jnp.sum(objective(critic_params, o_tm1, a, q)[0]))(a)
    mean_grad = jax.grad(lambda a: jnp.sum(jnp.mean(z_of(a), axis=-1)))(a)
    return risk_grad, mean_grad

  return SDPGLosses(critic=critic, actor=actor, action_gradients=action_gradients)
