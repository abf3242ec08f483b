"""The SDPG learner (Algorithm 1 of the paper): a pure, jitted ``update(state, batch) -> (state, metrics)``."""
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from agents.sdpg.config import SDPGConfig
from agents.sdpg.losses import make_losses
from agents.sdpg.networks import SDPGNetworks
from risk import RiskMeasure
from sdpg_control import diagnostics as diagnostics_lib
from sdpg_control import learners, types


class TrainingState(NamedTuple):
  """Parameters, target parameters, optimiser states and the update count.

  The generator noise is drawn on the host by :class:`NoiseSampler` (whose numpy generator is saved beside this
  state), not from a jax key in the state: on XLA CPU, drawing it inside the update cost 5.5 ms of a 22 ms step,
  drawing it with numpy 0.55 ms (measured; agents/sdpg/README.md).
  """
  policy_params: Any
  critic_params: Any
  target_policy_params: Any
  target_critic_params: Any
  policy_opt_state: Any
  critic_opt_state: Any
  steps: jnp.ndarray


class SDPGBatch(NamedTuple):
  """One update's inputs: transitions [B], the generator noise [3, B, n, d] (online, target, actor) and the target
  policy smoothing noise eps [B, A] ~ N(0, I) (None when ``target_policy_noise`` is 0)."""
  transitions: types.Transition
  noise: Any
  target_action_noise: Any = None


class NoiseSampler:
  """Seeded standard-normal noise q ~ N(0, I) of shape [3, B, n, d]: independent draws for the online critic
  samples, the target samples and the actor. ``smoothing()`` draws the target policy smoothing noise [B, A] from the
  same stream (only when smoothing is on, so runs without it draw exactly what they drew before)."""

  def __init__(self, seed: int, batch_size: int, num_samples: int, noise_dim: int, act_dim: int = 1):
    self._rng = np.random.default_rng(seed)
    self._shape = (3, batch_size, num_samples, noise_dim)
    self._smoothing_shape = (batch_size, act_dim)

  def __call__(self) -> np.ndarray:
    return self._rng.standard_normal(self._shape, dtype=np.float32)

  def smoothing(self) -> np.ndarray:
    return self._rng.standard_normal(self._smoothing_shape, dtype=np.float32)

  def save(self):
    return self._rng.bit_generator.state

  def restore(self, state):
    self._rng.bit_generator.state = state


def _optimisers(config: SDPGConfig):
  return optax.adam(config.policy_learning_rate), optax.adam(config.critic_learning_rate)


def make_initial_state(networks: SDPGNetworks, config: SDPGConfig, key) -> TrainingState:
  key_policy, key_critic = jax.random.split(key)
  policy_params = networks.policy_init(key_policy)
  critic_params = networks.critic_init(key_critic)
  policy_opt, critic_opt = _optimisers(config)
  return TrainingState(policy_params, critic_params, policy_params, critic_params, policy_opt.init(policy_params),
                       critic_opt.init(critic_params), jnp.zeros((), jnp.int32))


def make_update(networks: SDPGNetworks, config: SDPGConfig, risk_measure: RiskMeasure) -> Callable:
  """One critic and one actor step from the pre-update parameters, then soft target updates with rate tau; with
  ``policy_delay`` d > 1 the actor step and the target updates run at every d-th update only (TD3)."""
  losses = make_losses(networks, config, risk_measure)
  policy_opt, critic_opt = _optimisers(config)

  def update(state: TrainingState, batch: SDPGBatch):
    transitions = batch.transitions
    q_tm1, q_t, q_actor = batch.noise[0], batch.noise[1], batch.noise[2]
    (critic_loss, critic_aux), critic_grads = jax.value_and_grad(losses.critic, has_aux=True)(
        state.critic_params, state.target_critic_params, state.target_policy_params, transitions, q_tm1, q_t,
        batch.target_action_noise)
    critic_updates, critic_opt_state = critic_opt.update(critic_grads, state.critic_opt_state)
    critic_params = optax.apply_updates(state.critic_params, critic_updates)
    steps = state.steps + 1

    def actor_and_targets(state, critic_params):
      (actor_loss, actor_aux), policy_grads = jax.value_and_grad(losses.actor, has_aux=True)(
          state.policy_params, state.critic_params, transitions.observation, q_actor)
      return learners.apply_actor_step(policy_opt, state, critic_params, policy_grads, config.target_update_tau,
                                       actor_loss, actor_aux)

    (policy_params, policy_opt_state, target_policy, target_critic), actor_metrics = learners.every(
        config.policy_delay, steps, actor_and_targets, learners.hold_actor, state, critic_params)
    new_state = TrainingState(policy_params, critic_params, target_policy, target_critic, policy_opt_state,
                              critic_opt_state, steps)
    return new_state, learners.update_metrics(critic_loss, critic_aux, critic_grads, actor_metrics)

  return update


def make_diagnostics(networks: SDPGNetworks, config: SDPGConfig, risk_measure: RiskMeasure) -> Callable:
  """``diagnostics(state, batch)``: the cosine between the risk measure's and the mean's action gradients, and the
  percentiles of the policy's |pre-tanh output| (after the update, on its batch)."""
  losses = make_losses(networks, config, risk_measure)

  def diagnostics(state: TrainingState, batch: SDPGBatch):
    g_risk, g_mean = losses.action_gradients(state.policy_params, state.critic_params,
                                             batch.transitions.observation, batch.noise[2])
    u = networks.policy_pre_tanh(state.policy_params, batch.transitions.observation)
    return diagnostics_lib.actor_diagnostics(g_risk, g_mean, u)

  return diagnostics


class SDPGLearner(learners.JaxLearner):
  """The shared learner shell; each step draws a replay batch and its generator noise."""

  def __init__(self, networks: SDPGNetworks, config: SDPGConfig, risk_measure: RiskMeasure, seed: int, sample):
    self._noise = NoiseSampler(seed + 1, config.batch_size, config.num_samples, networks.noise_dim,
                               networks.act_dim)
    smoothing = config.target_policy_noise > 0.0

    # One jitted program: op by op, the initialisation compiled some 70 tiny programs (13.5 s of a 16 s learner
    # start, tiny networks, 2-core CPU).
    initial_state = jax.jit(lambda key: make_initial_state(networks, config, key))(jax.random.PRNGKey(seed))

    def batch():
      return SDPGBatch(sample(), self._noise(), self._noise.smoothing() if smoothing else None)

    super().__init__(make_update(networks, config, risk_measure),
                     initial_state,
                     batch,
                     {"policy": lambda s: s.policy_params, "critic": lambda s: s.critic_params},
                     make_diagnostics(networks, config, risk_measure))

  def save(self):
    return {"training_state": super().save(), "noise_rng": self._noise.save()}

  def restore(self, state):
    super().restore(state["training_state"])
    self._noise.restore(state["noise_rng"])
