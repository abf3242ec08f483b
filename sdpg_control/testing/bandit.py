"""A one-step risky bandit with a known answer for each risk measure (for tests of the actor objectives).

One action component ``a`` in [-1, 1] sets the share ``w = (a + 1) / 2`` of a gamble ``X`` taken on top of a safe
payoff 0.2: ``r = 0.2 + w (X - 0.2)``, ``X = +1.5`` with probability 0.9 and ``-5`` with probability 0.1. The episode
ends after the one step (discount 0), and the observation is the constant 1 (not 0: a layer-normalised first layer
of a zero input, plus a level feature, would see only the feature's sign). Since every distorted expectation rho is
translation-equivariant and positively homogeneous, ``rho(r) = 0.2 + w (rho(X) - 0.2)``: the best action is ``a = +1``
when ``rho(X) > 0.2`` and ``a = -1`` when ``rho(X) < 0.2``.

- mean: E[X] = 0.9 * 1.5 - 0.1 * 5 = 1.35 - 0.5 = 0.85 > 0.2, so the neutral actor takes the gamble (a = +1);
- CVaR_alpha for alpha <= 0.1: -5; for alpha > 0.1: (0.1 * (-5) + (alpha - 0.1) * 1.5) / alpha
  = (1.5 alpha - 0.65) / alpha, which exceeds 0.2 exactly when 1.3 alpha > 0.65, i.e. alpha > 0.5: a CVaR-alpha
  actor plays safe (a = -1) below alpha = 0.5 and gambles above it.
"""
import numpy as np

from sdpg_control import specs, types
from sdpg_control.testing import fakes

SAFE = 0.2
WIN, LOSS, LOSS_PROB = 1.5, -5.0, 0.1
CVAR_SWITCH = 0.5  # the level above which CVaR_alpha prefers the gamble


def bandit_spec() -> specs.EnvironmentSpec:
  return specs.make_environment_spec(fakes.FakeEnvironment(obs_dim=1, act_dim=1))


def bandit_transitions(num: int, seed: int = 0) -> types.Transition:
  """``num`` one-step transitions under uniformly random actions: a [num, 1], r [num], discount 0."""
  rng = np.random.default_rng(seed)
  a = rng.uniform(-1.0, 1.0, size=(num, 1)).astype(np.float32)
  x = np.where(rng.uniform(size=num) < LOSS_PROB, LOSS, WIN)
  w = (a[:, 0] + 1.0) / 2.0
  r = (SAFE + w * (x - SAFE)).astype(np.float32)
  o = np.ones((num, 1), np.float32)
  return types.Transition(observation=o, action=a, reward=r, discount=np.zeros(num, np.float32), next_observation=o)


def sampler(data: types.Transition, batch_size: int, seed: int = 0):
  """A ``sample()`` of uniform batches [batch_size] from ``data``."""
  rng = np.random.default_rng(seed)
  size = len(data.reward)

  def sample():
    idx = rng.integers(0, size, batch_size)
    return types.Transition(*(field[idx] for field in data))

  return sample
