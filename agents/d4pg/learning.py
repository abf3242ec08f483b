"""The D4PG learner: a pure, jitted ``update(state, batch) -> (state, metrics)`` and its thin shell."""
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import optax
from absl import logging

from agents.d4pg.config import D4PGConfig
from agents.d4pg.losses import make_losses
from agents.d4pg.networks import D4PGNetworks
from risk import RiskMeasure
from sdpg_control import diagnostics as diagnostics_lib
from sdpg_control import learners, types


class TrainingState(NamedTuple):
  """Parameters, target parameters, optimiser states and the update count (D4PG's update draws no randomness)."""
  policy_params: Any
  critic_params: Any
  target_policy_params: Any
  target_critic_params: Any
  policy_opt_state: Any
  critic_opt_state: Any
  steps: jnp.ndarray


def make_initial_state(networks: D4PGNetworks, config: D4PGConfig, key) -> TrainingState:
  key_policy, key_critic = jax.random.split(key)
  policy_params = networks.policy_init(key_policy)
  critic_params = networks.critic_init(key_critic)
  policy_opt, critic_opt = _optimisers(config)
  return TrainingState(policy_params, critic_params, policy_params, critic_params, policy_opt.init(policy_params),
                       critic_opt.init(critic_params), jnp.zeros((), jnp.int32))


def _optimisers(config: D4PGConfig):
  return optax.adam(config.policy_learning_rate), optax.adam(config.critic_learning_rate)


def make_update(networks: D4PGNetworks, config: D4PGConfig, risk_measure: RiskMeasure) -> Callable:
  """``update(state, batch)``: one critic and one actor step, both from the pre-update parameters (as Acme); with
  ``policy_delay`` d > 1 the actor step and the Polyak target updates run at every d-th update only (TD3)."""
  losses = make_losses(networks, config, risk_measure)
  policy_opt, critic_opt = _optimisers(config)

  def update(state: TrainingState, batch: types.Transition):
    (critic_loss, critic_aux), critic_grads = jax.value_and_grad(losses.critic, has_aux=True)(
        state.critic_params, state.target_critic_params, state.target_policy_params, batch)
    critic_updates, critic_opt_state = critic_opt.update(critic_grads, state.critic_opt_state)
    critic_params = optax.apply_updates(state.critic_params, critic_updates)
    steps = state.steps + 1

    def actor_step(state, critic_params):
      (actor_loss, actor_aux), policy_grads = jax.value_and_grad(losses.actor, has_aux=True)(
          state.policy_params, state.critic_params, batch.observation)
      # Polyak targets move with the actor step (TD3's delay); a periodic copy (tau None) below
      return learners.apply_actor_step(policy_opt, state, critic_params, policy_grads, config.target_update_tau,
                                       actor_loss, actor_aux)

    (policy_params, policy_opt_state, target_policy, target_critic), actor_metrics = learners.every(
        config.policy_delay, steps, actor_step, learners.hold_actor, state, critic_params)
    if config.target_update_tau is None:   # a copy every target_update_period updates, whatever the delay
      target_policy, target_critic = optax.periodic_update(
          (policy_params, critic_params), (target_policy, target_critic), steps, config.target_update_period)
    new_state = TrainingState(policy_params, critic_params, target_policy, target_critic, policy_opt_state,
                              critic_opt_state, steps)
    return new_state, learners.update_metrics(critic_loss, critic_aux, critic_grads, actor_metrics)

  return update


def make_diagnostics(networks: D4PGNetworks, config: D4PGConfig, risk_measure: RiskMeasure) -> Callable:
  """``diagnostics(state, batch)``: the cosine between the risk measure's and the mean's action gradients, and the
  percentiles of the policy's |pre-tanh output| (after the update, on its batch)."""
  losses = make_losses(networks, config, risk_measure)

  def diagnostics(state: TrainingState, batch: types.Transition):
    g_risk, g_mean = losses.action_gradients(state.policy_params, state.critic_params, batch.observation)
    u = networks.policy_pre_tanh(state.policy_params, batch.observation)
    return diagnostics_lib.actor_diagnostics(g_risk, g_mean, u)

  return diagnostics


class D4PGLearner(learners.JaxLearner):
  """The shared learner shell, plus a warning when the target keeps falling off the support."""

  def __init__(self, networks: D4PGNetworks, config: D4PGConfig, risk_measure: RiskMeasure, key, sample):
    # One jitted program: op by op, the initialisation compiled a tiny program per operation (a tiny SDPG learner:
    # some 70, 13.5 s of its 16.4 s start on a 2-core CPU).
    initial_state = jax.jit(lambda k: make_initial_state(networks, config, k))(key)
    super().__init__(make_update(networks, config, risk_measure), initial_state, sample,
                     {"policy": lambda s: s.policy_params, "critic": lambda s: s.critic_params},
                     make_diagnostics(networks, config, risk_measure))
    self._threshold = config.clipped_support_warning
    self._support = (config.vmin, config.vmax)
    self._clipped_ema = None
    self._warned = False
    self._num_steps = 0

  def _after_updates(self, num_updates, metrics, stacked):
    """Every 100 updates, the moving average of the target mass clipped at the support's ends (the latest
    update's); warns once above the threshold. Only every 100: reading a metric waits for the update, which would
    stall jax's async dispatch."""
    before, self._num_steps = self._num_steps, self._num_steps + num_updates
    if self._warned or self._num_steps // 100 == before // 100:
      return
    last = (lambda key: metrics[key][-1]) if stacked else (lambda key: metrics[key])
    clipped = float(last("clipped_low")) + float(last("clipped_high"))
    self._clipped_ema = clipped if self._clipped_ema is None else 0.9 * self._clipped_ema + 0.1 * clipped
    if self._num_steps >= 500 and self._clipped_ema > self._threshold:
      logging.warning("D4PG: %.1f%% of the target mass falls outside the support [%g, %g] (moving average); "
                      "widen vmin/vmax (agents.d4pg.builder.suggest_support)", 100 * self._clipped_ema,
                      *self._support)
      self._warned = True
