"""The SDPG learner (Algorithm 1 of the paper): a pure, jitted ``update(state, batch) -> (state, metrics)``."""
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import optax

from agents.sdpg.config import SDPGConfig
from agents.sdpg.losses import make_losses
from agents.sdpg.networks import SDPGNetworks
from risk import RiskMeasure
from sdpg_control import learners, types


class TrainingState(NamedTuple):
  policy_params: Any
  critic_params: Any
  target_policy_params: Any
  target_critic_params: Any
  policy_opt_state: Any
  critic_opt_state: Any
  key: jnp.ndarray
  steps: jnp.ndarray


def _optimisers(config: SDPGConfig):
  return optax.adam(config.policy_learning_rate), optax.adam(config.critic_learning_rate)


def make_initial_state(networks: SDPGNetworks, config: SDPGConfig, key) -> TrainingState:
  key_policy, key_critic, key = jax.random.split(key, 3)
  policy_params = networks.policy_init(key_policy)
  critic_params = networks.critic_init(key_critic)
  policy_opt, critic_opt = _optimisers(config)
  return TrainingState(policy_params, critic_params, policy_params, critic_params, policy_opt.init(policy_params),
                       critic_opt.init(critic_params), key, jnp.zeros((), jnp.int32))


def make_update(networks: SDPGNetworks, config: SDPGConfig, risk_measure: RiskMeasure) -> Callable:
  """One critic and one actor step from the pre-update parameters, then soft target updates with rate tau."""
  losses = make_losses(networks, config, risk_measure)
  policy_opt, critic_opt = _optimisers(config)

  def update(state: TrainingState, batch: types.Transition):
    key, key_critic, key_actor = jax.random.split(state.key, 3)
    (critic_loss, critic_aux), critic_grads = jax.value_and_grad(losses.critic, has_aux=True)(
        state.critic_params, state.target_critic_params, state.target_policy_params, batch, key_critic)
    (actor_loss, actor_aux), policy_grads = jax.value_and_grad(losses.actor, has_aux=True)(
        state.policy_params, state.critic_params, batch.observation, key_actor)
    critic_updates, critic_opt_state = critic_opt.update(critic_grads, state.critic_opt_state)
    policy_updates, policy_opt_state = policy_opt.update(policy_grads, state.policy_opt_state)
    critic_params = optax.apply_updates(state.critic_params, critic_updates)
    policy_params = optax.apply_updates(state.policy_params, policy_updates)
    target_policy, target_critic = optax.incremental_update(
        (policy_params, critic_params), (state.target_policy_params, state.target_critic_params),
        config.target_update_tau)
    new_state = TrainingState(policy_params, critic_params, target_policy, target_critic, policy_opt_state,
                              critic_opt_state, key, state.steps + 1)
    metrics = {"critic_loss": critic_loss, "actor_loss": actor_loss, **critic_aux, **actor_aux,
               "critic_grad_norm": optax.global_norm(critic_grads), "policy_grad_norm": optax.global_norm(policy_grads)}
    return new_state, metrics

  return update


def make_learner(networks: SDPGNetworks, config: SDPGConfig, risk_measure: RiskMeasure, key, sample):
  return learners.JaxLearner(make_update(networks, config, risk_measure),
                             make_initial_state(networks, config, key), sample,
                             {"policy": lambda s: s.policy_params, "critic": lambda s: s.critic_params})
