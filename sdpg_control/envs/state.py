"""The random state of an environment, so that a resumed run replays the same episodes from an episode boundary."""
from typing import Any, Optional

import numpy as np


def _random_state_holder(environment):
  try:
    task = environment.task
  except AttributeError:
    return None
  random = getattr(task, "random", None)
  return random if isinstance(random, np.random.RandomState) else None


def get_random_state(environment) -> Optional[list]:
  """The task's ``numpy.random.RandomState`` state as a list (None for environments without one)."""
  holder = _random_state_holder(environment)
  if holder is None:
    return None
  return list(holder.get_state())


def set_random_state(environment, state: Optional[Any]) -> None:
  holder = _random_state_holder(environment)
  if holder is None or state is None:
    return
  name, keys, pos, has_gauss, cached = state
  holder.set_state((str(name), np.asarray(keys, np.uint32), int(pos), int(has_gauss), float(cached)))
