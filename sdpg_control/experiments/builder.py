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
