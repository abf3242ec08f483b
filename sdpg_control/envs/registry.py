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

RENDERING_OFF = ("", "disable", "off")
"""MUJOCO_GL values under which no rendering context exists (this toolkit sets "disable" unless told otherwise)."""


def rendering_enabled() -> bool:
  """Whether MUJOCO_GL names a rendering backend (egl, osmesa, glfw)."""
  return os.environ.get("MUJOCO_GL", "").lower() not in RENDERING_OFF


def register(name: str, factory: TaskFactory, description: str = "") -> None:
  """Adds a task; re-registering a name is an error (two modules would fight over it)."""
  if name in _REGISTRY:
    raise ValueError(f"task {name!r} is already registered")
  _REGISTRY[name] = TaskInfo(name, factory, description)


def _control_suite_factory(domain: str, task: str) -> TaskFactory:
  def factory(seed: int, task_kwargs: dict) -> dm_env.Environment:
    from dm_control import suite  # imported lazily: mujoco start-up is not free
    if (domain, task) == ("quadruped", "escape"):
      return _quadruped_escape(seed, task_kwargs)
    return suite.load(domain, task, task_kwargs={"random": seed, **task_kwargs})
  return factory


def _quadruped_escape(seed: int, task_kwargs: dict) -> dm_env.Environment:
  """dm_control's quadruped_escape, built as ``suite.quadruped.escape`` does, with a Physics that reports no
  rendering context when none is configured.

  Escape's ``initialize_episode`` writes a new random terrain into ``model.hfield_data`` (physics) and then, if
  ``physics.contexts`` is truthy, uploads it to the renderer (rendering only). dm_control's ``contexts`` property
  creates a context on first use, which fails without an OpenGL backend; here it is None headless, so only the
  upload is skipped and the physics is unchanged. With a backend (MUJOCO_GL=egl/osmesa) it is dm_control's own.
  """
  from dm_control.rl import control
  from dm_control.suite import common, quadruped

  class Physics(quadruped.Physics):
    @property
    def contexts(self):
      return super().contexts if rendering_enabled() else None

  physics = Physics.from_xml_string(quadruped.make_model(floor_size=40, terrain=True, rangefinders=True),
                                    common.ASSETS)
  kwargs = dict(task_kwargs)
  time_limit = kwargs.pop("time_limit", quadruped._DEFAULT_TIME_LIMIT)
  return control.Environment(physics, quadruped.Escape(random=seed, **kwargs), time_limit=time_limit,
                             control_timestep=quadruped._CONTROL_TIMESTEP)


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
