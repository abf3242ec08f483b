"""Wires the SDPG config, networks, learner and policies together for the experiment driver."""
import functools

import jax
import numpy as np

from agents.sdpg import acting
from agents.sdpg.config import SDPGConfig
from agents.sdpg.learning import SDPGLearner
from agents.sdpg.networks import make_networks, sample_noise
from sdpg_control.experiments.builder import AgentBuilder, ReturnDistribution


def generate_return_samples(networks, critic_params, observations, actions, seed: int, num_samples: int):
  """Any number of return samples of the trained critic (the paper's Figure 3: trained with 51, sampled with 200).

  observations [B, O], actions [B, A] -> z [B, K num_samples], sorted ascending: num_samples from each of the K =
  ``num_critics`` generators, pooled (their equal-weight mixture, as the actor sees it). One jitted program per
  (networks, num_samples, shapes); op by op, the critic compiled a tiny program per operation at every new shape.
  """
  return _return_samples(networks, num_samples, critic_params, observations, actions, jax.numpy.asarray(seed))


@functools.partial(jax.jit, static_argnums=(0, 1))
def _return_samples(networks, num_samples, critic_params, observations, actions, seed):
  q = sample_noise(jax.random.PRNGKey(seed), (observations.shape[0], num_samples, networks.noise_dim))
  return jax.numpy.sort(networks.critic_apply(critic_params, observations, actions, q), axis=-1)


class SDPGBuilder(AgentBuilder):
  name = "sdpg"

  def __init__(self, config: SDPGConfig = SDPGConfig()):
    super().__init__(config)

  def make_networks(self, spec):
    return make_networks(spec, self.config)

  def make_learner(self, spec, risk_measure, seed, sample):
    return SDPGLearner(self.networks(spec), self.config, risk_measure, int(seed), sample)

  def make_policy(self, spec, evaluation):
    networks = self.networks(spec)
    if evaluation:
      return acting.make_evaluation_policy(networks)
    return acting.make_behaviour_policy(networks, self.config)

  def return_distribution(self, spec, critic_params, observations, actions, seed, num_samples=None):
    n = self.config.num_samples if num_samples is None else int(num_samples)
    z = generate_return_samples(self.networks(spec), critic_params, observations, actions,
                                int(seed), n)
    return ReturnDistribution(samples=np.asarray(z))
