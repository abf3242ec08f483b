"""The task registry: every name that ``--task`` accepts, and the factory behind it.

Control Suite tasks are named ``domain_task`` (``walker_walk``, ``ball_in_cup_catch``, ``humanoid_CMU_run``). Other
modules (risky variants) add their own names with :func:`register`. An unknown name raises :class:`UnknownTaskError`
with the closest matches and how to list every task.
"""
import difflib
import os
from typing import Callable, Dict, NamedTuple

import dm_env

# (seed, task_kwargs) -> a raw (unwrapped) dm_env environment. task_kwargs may hold ``time_limit`` (seconds).
TaskFactory = Callable[[int, dict], dm_env.Environment]


class TaskInfo(NamedTuple):
  name: str
  factory: TaskFactory
  description: str


class UnknownTaskError(ValueError):
  """Raised for a task name that is not in the registry."""


_REGISTRY: Dict[str, TaskInfo] = {}

# Control Suite tasks whose reset needs a rendering context (headless runs use MUJOCO_GL=disable by default).
NEEDS_RENDERER = frozenset({"quadruped_escape"})


def register(name: str, factory: TaskFactory, description: str = "") -> None:
  """Adds a task; re-registering a name is an error (two modules would fight over it)."""
  if name in _REGISTRY:
    raise ValueError(f"task {name!r} is already registered")
  _REGISTRY[name] = TaskInfo(name, factory, description)


def _control_suite_factory(domain: str, task: str) -> TaskFactory:
  def factory(seed: int, task_kwargs: dict) -> dm_env.Environment:
    from dm_control import suite  # imported lazily: mujoco start-up is not free
    name = f"{domain}_{task}"
    if name in NEEDS_RENDERER and os.environ.get("MUJOCO_GL", "") in ("", "disable"):
      raise RuntimeError(
          f"task {name!r} needs an OpenGL backend even without rendering (dm_control uploads its terrain to the "
          "renderer at every reset); set MUJOCO_GL=egl or MUJOCO_GL=osmesa (apt-get install libosmesa6) and retry")
    return suite.load(domain, task, task_kwargs={"random": seed, **task_kwargs})
  return factory


def _register_control_suite() -> None:
  from dm_control import suite
  for domain, task in suite.ALL_TASKS:
    register(f"{domain}_{task}", _control_suite_factory(domain, task), f"dm_control.suite {domain}/{task}")


def all_tasks() -> list[str]:
  """Every registered task name, sorted."""
  _ensure_loaded()
  return sorted(_REGISTRY)


def get(name: str) -> TaskInfo:
  """The registry entry of ``name``; raises :class:`UnknownTaskError` with suggestions."""
  _ensure_loaded()
  if name in _REGISTRY:
    return _REGISTRY[name]
  close = difflib.get_close_matches(name, list(_REGISTRY), n=5, cutoff=0.5)
  hint = f" Did you mean: {', '.join(close)}?" if close else ""
  raise UnknownTaskError(
      f"unknown task {name!r}.{hint} Tasks are named domain_task (e.g. walker_walk); "
      "list them all with `python launch/run.py --list_tasks` or sdpg_control.envs.all_tasks().")


_LOADED = False


def _ensure_loaded() -> None:
  global _LOADED
  if not _LOADED:
    _LOADED = True
    _register_control_suite()
    from sdpg_control.envs import risky  # the risky variants register themselves here
    risky.register_all()
