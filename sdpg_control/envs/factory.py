"""``make_environment``: a registered task, with its modifiers, wrapped for the agents of this toolkit."""
from typing import NamedTuple

import dm_env

from sdpg_control.envs import perturbations, registry, wrappers


class TaskSpec(NamedTuple):
  """A parsed task name: the registered base task and its modifiers [(name, {parameter: value})]."""
  base: registry.TaskInfo
  modifiers: tuple


def _modifier_help() -> str:
  return "; ".join(f"+{name}" + "".join(f"[:{p}=<number>]" for p in params)
                   for name, (_, params) in perturbations.MODIFIERS.items())


def parse_task(task: str) -> TaskSpec:
  """Parses ``base[+modifier[:key=value]...]...``; raises :class:`registry.UnknownTaskError` naming the bad part."""
  if not isinstance(task, str) or not task:
    raise registry.UnknownTaskError(f"task must be a non-empty name, got {task!r}")
  base_name, *parts = task.split("+")
  base = registry.get(base_name)
  modifiers = []
  for part in parts:
    name, *assignments = part.split(":")
    if name not in perturbations.MODIFIERS:
      raise registry.UnknownTaskError(
          f"task {task!r}: unknown modifier {('+' + name)!r}; modifiers are: {_modifier_help()}")
    _, allowed = perturbations.MODIFIERS[name]
    kwargs = {}
    for assignment in assignments:
      key, eq, value = assignment.partition("=")
      if not eq or key not in allowed:
        raise registry.UnknownTaskError(
            f"task {task!r}: modifier +{name} takes {', '.join(f'{p}=<number>' for p in allowed)}, got {assignment!r}")
      try:
        kwargs[key] = allowed[key](value)
      except ValueError:
        raise registry.UnknownTaskError(f"task {task!r}: +{name}:{key} must be a number, got {value!r}") from None
    modifiers.append((name, kwargs))
  return TaskSpec(base, tuple(modifiers))


def make_environment(task: str, seed: int = 0, action_repeat: int = 1,
                     time_limit: float | None = None) -> dm_env.Environment:
  """Builds ``task`` with a flat float32 observation [O], canonical actions [A] in [-1, 1], float32 reward/discount.

  Args:
    task: a registered name (``walker_walk``; see ``registry.all_tasks()``), optionally with modifiers
      (``walker_walk+push:force=50``; see ``perturbations``).
    seed: seeds the task's random state (and each modifier's), so that ``reset`` and every step are reproducible.
    action_repeat: how many physics control steps each action is held for (1 = none).
    time_limit: episode length in seconds (the task's own when None; 1000 control steps on most tasks).
  """
  parsed = parse_task(task)
  if action_repeat < 1:
    raise ValueError(f"action_repeat must be >= 1, got {action_repeat}")
  task_kwargs = {} if time_limit is None else {"time_limit": float(time_limit)}
  env = parsed.base.factory(int(seed), task_kwargs)
  for position, (name, kwargs) in enumerate(parsed.modifiers):
    wrapper_cls, _ = perturbations.MODIFIERS[name]
    try:
      env = wrapper_cls(env, seed=(int(seed) * 7919 + 104729 * (position + 1)) % (2 ** 32), **kwargs)
    except ValueError as e:
      raise registry.UnknownTaskError(f"task {task!r}: {e}") from None
  env = wrappers.FlattenObservation(env)
  env = wrappers.CanonicalAction(env)
  if action_repeat > 1:
    env = wrappers.ActionRepeat(env, action_repeat)
  return wrappers.SinglePrecision(env)
