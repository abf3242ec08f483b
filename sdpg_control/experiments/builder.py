"""What an agent gives the experiment driver: its learner, its policies and a view of its critic."""
import abc
from typing import Any, Callable, NamedTuple, Optional

from sdpg_control import core, specs


class ReturnDistribution(NamedTuple):
  """A critic's predicted return distribution at a batch of (o, a): samples [B, N] or probs [B, K] on atoms [K]."""
  samples: Optional[Any] = None
  probs: Optional[Any] = None
  atoms: Optional[Any] = None


class AgentBuilder(abc.ABC):
  """Builds an agent's parts from an EnvironmentSpec. ``config`` is the agent's frozen config dataclass."""

  name: str
  config: Any

  def __init__(self, config):
    self.config = config
    self._networks = {}

  @abc.abstractmethod
  def make_networks(self, spec: specs.EnvironmentSpec):
    """The agent's networks (pure init/apply pairs) for ``spec``."""

  def networks(self, spec: specs.EnvironmentSpec):
    """:meth:`make_networks`, built once per (observation, action) size and reused by learner and policies."""
    key = (spec.obs_dim, spec.act_dim)
    if key not in self._networks:
      self._networks[key] = self.make_networks(spec)
    return self._networks[key]

  @abc.abstractmethod
  def make_learner(self, spec: specs.EnvironmentSpec, risk_measure, seed: int,
                   sample: Callable) -> core.Learner:
    """The learner; ``sample()`` returns a batch [batch_size] of Transitions from replay."""

  @abc.abstractmethod
  def make_policy(self, spec: specs.EnvironmentSpec, evaluation: bool) -> Callable:
    """A pure ``(policy_params, key, observation [O]) -> action [A]``; deterministic when ``evaluation``."""

  @abc.abstractmethod
  def return_distribution(self, spec: specs.EnvironmentSpec, critic_params, observations, actions, seed: int,
                          num_samples: Optional[int] = None) -> ReturnDistribution:
    """The critic's return distribution at (observations [B, O], actions [B, A])."""
