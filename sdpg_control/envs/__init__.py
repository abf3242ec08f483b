"""DeepMind Control Suite environments for the toolkit: factory, wrappers and the task registry."""
from sdpg_control.envs.factory import make_environment
from sdpg_control.envs.registry import UnknownTaskError, all_tasks, get as get_task, register

__all__ = ["make_environment", "UnknownTaskError", "all_tasks", "get_task", "register"]
