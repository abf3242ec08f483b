"""Helpers to exercise an agent's learner on random data from a fake environment's spec."""
import numpy as np

from sdpg_control import specs, types
from sdpg_control.testing import fakes


def fake_spec(obs_dim: int = 3, act_dim: int = 2) -> specs.EnvironmentSpec:
  return specs.make_environment_spec(fakes.FakeEnvironment(obs_dim=obs_dim, act_dim=act_dim))


def random_transitions(spec: specs.EnvironmentSpec, batch_size: int, seed: int = 0) -> types.Transition:
  rng = np.random.default_rng(seed)
  return types.Transition(
      observation=rng.normal(size=(batch_size, spec.obs_dim)).astype(np.float32),
      action=rng.uniform(-1, 1, size=(batch_size, spec.act_dim)).astype(np.float32),
      reward=rng.uniform(0, 1, size=(batch_size,)).astype(np.float32),
      discount=(0.99 ** 5 * (rng.uniform(size=(batch_size,)) > 0.1)).astype(np.float32),
      next_observation=rng.normal(size=(batch_size, spec.obs_dim)).astype(np.float32))


def batch_sampler(spec: specs.EnvironmentSpec, batch_size: int, seed: int = 0):
  """A ``sample()`` that cycles through a few fixed random batches (deterministic)."""
  batches = [random_transitions(spec, batch_size, seed + i) for i in range(4)]
  state = {"i": 0}

  def sample():
    state["i"] += 1
    return batches[state["i"] % len(batches)]

  return sample
