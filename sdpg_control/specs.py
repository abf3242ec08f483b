"""EnvironmentSpec: the shapes and bounds an agent is built from."""
from typing import NamedTuple

import dm_env
from dm_env import specs


class EnvironmentSpec(NamedTuple):
  """Specs of a (wrapped) environment: flat observations, canonical actions, scalar rewards and discounts."""
  observations: specs.Array
  actions: specs.BoundedArray
  rewards: specs.Array
  discounts: specs.BoundedArray

  @property
  def obs_dim(self) -> int:
    return int(self.observations.shape[-1])

  @property
  def act_dim(self) -> int:
    return int(self.actions.shape[-1])


def make_environment_spec(environment: dm_env.Environment) -> EnvironmentSpec:
  """Reads the four specs of ``environment`` (expects flat observations: see ``envs.wrappers``)."""
  obs_spec = environment.observation_spec()
  if not isinstance(obs_spec, specs.Array) or len(obs_spec.shape) != 1:
    raise ValueError(
        f"expected a flat observation spec of shape [O], got {obs_spec!r}; "
        "wrap the environment with sdpg_control.envs.wrappers.FlattenObservation")
  return EnvironmentSpec(
      observations=obs_spec,
      actions=environment.action_spec(),
      rewards=environment.reward_spec(),
      discounts=environment.discount_spec(),
  )
