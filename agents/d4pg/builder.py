"""Wires the D4PG config, networks, learner and policies together for the experiment driver."""
import jax
import numpy as np

from agents.d4pg import acting
from agents.d4pg.config import D4PGConfig
from agents.d4pg.learning import D4PGLearner
from agents.d4pg.networks import make_networks
from sdpg_control.experiments.builder import AgentBuilder, ReturnDistribution


def suggest_support(reward_min: float = 0.0, reward_max: float = 1.0, discount: float = 0.99,
                    margin: float = 0.5) -> tuple[float, float]:
  """A (vmin, vmax) that holds every discounted return ``sum_t gamma^t r_t``, ``r_t`` in [reward_min, reward_max].

  The returns lie in ``[reward_min / (1 - gamma), reward_max / (1 - gamma)]`` (for an infinite horizon, and for the
  bootstrapped targets of a truncated one); the support adds ``margin`` times that width on both sides, because early
  critics overshoot. Control Suite (rewards in [0, 1], gamma 0.99): returns in [0, 100], support [-50, 150]; Acme uses
  [-150, 150].
  """
  if not 0.0 <= discount < 1.0:
    raise ValueError(f"discount must be in [0, 1), got {discount}")
  lo, hi = reward_min / (1.0 - discount), reward_max / (1.0 - discount)
  width = max(hi - lo, 1e-6)
  return lo - margin * width, hi + margin * width


class D4PGBuilder(AgentBuilder):
  name = "d4pg"

  def __init__(self, config: D4PGConfig = D4PGConfig()):
    super().__init__(config)
    self._critic_probs = {}  # (obs_dim, act_dim) -> jitted softmax of the critic's logits, as networks()

  def make_networks(self, spec):
    return make_networks(spec, self.config)

  def make_learner(self, spec, risk_measure, seed, sample):
    return D4PGLearner(self.networks(spec), self.config, risk_measure, jax.random.PRNGKey(seed), sample)

  def make_policy(self, spec, evaluation):
    networks = self.networks(spec)
    if evaluation:
      return acting.make_evaluation_policy(networks)
    return acting.make_behaviour_policy(networks, self.config)

  def return_distribution(self, spec, critic_params, observations, actions, seed, num_samples=None):
    del seed, num_samples  # the categorical critic has a fixed resolution
    networks, key = self.networks(spec), (spec.obs_dim, spec.act_dim)
    if key not in self._critic_probs:  # one jitted program, not a tiny one per operation
      self._critic_probs[key] = jax.jit(lambda p, o, a: jax.nn.softmax(networks.critic_apply(p, o, a)))
    probs = self._critic_probs[key](critic_params, observations, actions)
    return ReturnDistribution(probs=np.asarray(probs), atoms=np.asarray(networks.atoms))
