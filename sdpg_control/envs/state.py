"""The random state of an environment, so that a resumed run replays the same episodes from an episode boundary.

The state is the task's ``numpy.random.RandomState`` (a list), or, when wrappers in the stack draw from their own
(``perturbations``), ``{"task": <list>, "wrappers": [<list>, ...]}``. Checkpoints made before wrappers had random
states hold the bare list, which still restores.
"""
from typing import Any, Optional

import numpy as np

from sdpg_control.envs import events


def _random_state_holder(environment):
  try:
    task = environment.task
  except AttributeError:
    return None
  random = getattr(task, "random", None)
  return random if isinstance(random, np.random.RandomState) else None


def _to_list(random: np.random.RandomState) -> list:
  return list(random.get_state())


def _set(random: np.random.RandomState, state) -> None:
  name, keys, pos, has_gauss, cached = state
  random.set_state((str(name), np.asarray(keys, np.uint32), int(pos), int(has_gauss), float(cached)))


def get_random_state(environment) -> Optional[Any]:
  """The environment's random state (see the module docstring); None for environments without one."""
  holder = _random_state_holder(environment)
  task_state = None if holder is None else _to_list(holder)
  wrapper_states = [_to_list(r) for r in events.wrapper_random_states(environment)]
  if not wrapper_states:
    return task_state
  return {"task": task_state, "wrappers": wrapper_states}


def set_random_state(environment, state: Optional[Any]) -> None:
  if state is None:
    return
  if isinstance(state, dict):
    task_state, wrapper_states = state.get("task"), state.get("wrappers", [])
  else:
    task_state, wrapper_states = state, []
  holder = _random_state_holder(environment)
  if holder is not None and task_state is not None:
    _set(holder, task_state)
  randoms = events.wrapper_random_states(environment)
  if len(randoms) != len(wrapper_states):
    raise ValueError(f"the saved environment state has {len(wrapper_states)} wrapper random states, this "
                     f"environment has {len(randoms)}: was it built from the same task name?")
  for random, saved in zip(randoms, wrapper_states):
    _set(random, saved)
