"""``make_environment``: a registered task, wrapped for the agents of this toolkit."""
import dm_env

from sdpg_control.envs import registry, wrappers


def make_environment(task: str, seed: int = 0, action_repeat: int = 1,
                     time_limit: float | None = None) -> dm_env.Environment:
  """Builds ``task`` with a flat float32 observation [O], canonical actions [A] in [-1, 1], float32 reward/discount.

  Args:
    task: a registered name (``walker_walk``); see ``registry.all_tasks()``.
    seed: seeds the task's random state, so that ``reset`` and every step are reproducible.
    action_repeat: how many physics control steps each action is held for (1 = none).
    time_limit: episode length in seconds (the task's own when None; 1000 control steps on most tasks).
  """
  info = registry.get(task)
  if action_repeat < 1:
    raise ValueError(f"action_repeat must be >= 1, got {action_repeat}")
  task_kwargs = {} if time_limit is None else {"time_limit": float(time_limit)}
  env = info.factory(int(seed), task_kwargs)
  env = wrappers.FlattenObservation(env)
  env = wrappers.CanonicalAction(env)
  if action_repeat > 1:
    env = wrappers.ActionRepeat(env, action_repeat)
  return wrappers.SinglePrecision(env)
