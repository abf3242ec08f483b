"""DeepMind Control Suite environments for the toolkit: factory, wrappers, the task registry and its risky variants."""
from sdpg_control.envs import events
from sdpg_control.envs.events import episode_risk_events
from sdpg_control.envs.factory import make_environment, parse_task
from sdpg_control.envs.registry import UnknownTaskError, all_tasks, get as get_task, register

__all__ = ["make_environment", "parse_task", "episode_risk_events", "UnknownTaskError", "all_tasks", "get_task",
           "register", "events"]
