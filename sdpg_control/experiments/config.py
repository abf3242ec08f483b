"""The experiment's own settings, and ``key=value`` overrides of any frozen config dataclass."""
import dataclasses
import difflib
import re
import typing
from typing import Any, Optional


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
  """Everything about a training run that is not a hyperparameter of the agent."""
  task: str
  """Registered task name (sdpg_control.envs.all_tasks())."""
  agent: str = "sdpg"
  """Agent name: sdpg or d4pg."""
  risk: str = "neutral"
  """Risk spec of the actor objective (risk.parse)."""
  seed: int = 0
  """Seeds the environments, the networks, replay sampling, exploration and generator noise."""
  num_steps: int = 1_000_000
  """Environment steps of training (the paper: 1e6)."""
  eval_every: int = 10_000
  """Environment steps between evaluations."""
  eval_episodes: int = 10
  """Deterministic-policy episodes per evaluation."""
  updates_per_step: float = 1.0
  """Learner updates per environment step (Algorithm 1 of the paper: one)."""
  min_replay_size: Optional[int] = None
  """Transitions before learning starts; None takes the agent's config value."""
  checkpoint_every: int = 50_000
  """Environment steps between checkpoints (written at the next episode boundary)."""
  keep_checkpoints: int = 3
  """How many checkpoints to keep."""
  action_repeat: int = 1
  """Control steps each action is held for."""
  time_limit: Optional[float] = None
  """Episode length in seconds (None: the task's own, 1000 steps on most tasks)."""
  learner_log_every: int = 1000
  """Learner updates between rows of learner.csv."""


def _split_top_level(text: str) -> list[str]:
  """Splits ``a=1,b=(2,3)`` on the commas outside parentheses or brackets."""
  parts, depth, current = [], 0, ""
  for ch in text:
    if ch in "([":
      depth += 1
    elif ch in ")]":
      depth -= 1
    if ch == "," and depth == 0:
      parts.append(current)
      current = ""
    else:
      current += ch
  if current.strip():
    parts.append(current)
  return [p.strip() for p in parts if p.strip()]


def _convert(field: str, text: str, annotation) -> Any:
  origin = typing.get_origin(annotation)
  args = typing.get_args(annotation)
  if origin is typing.Union or (origin is not None and type(None) in args and len(args) == 2):
    inner = [a for a in args if a is not type(None)][0]
    if text.lower() in ("none", "null"):
      return None
    return _convert(field, text, inner)
  if origin in (tuple, list):
    body = text.strip()
    if body.startswith(("(", "[")) and body.endswith((")", "]")):
      body = body[1:-1]
    items = [t.strip() for t in re.split(r"[,x]", body) if t.strip()]  # (400,300) or 400x300
    item_type = args[0] if args else str
    return tuple(_convert(field, t, item_type) for t in items)
  if annotation is bool:
    if text.lower() in ("true", "1", "yes"):
      return True
    if text.lower() in ("false", "0", "no"):
      return False
    raise ValueError(f"config field {field!r} takes a bool (true/false), got {text!r}")
  if annotation is int:
    try:
      value = float(text)
    except ValueError:
      raise ValueError(f"config field {field!r} takes an int, got {text!r}") from None
    if not value.is_integer():
      raise ValueError(f"config field {field!r} takes an int, got {text!r}")
    return int(value)
  if annotation is float:
    try:
      return float(text)
    except ValueError:
      raise ValueError(f"config field {field!r} takes a float, got {text!r}") from None
  if annotation is str:
    return text
  raise ValueError(f"config field {field!r} has a type ({annotation}) that cannot be set from the command line")


def override_config(config, overrides: str):
  """Returns ``config`` (a frozen dataclass) with ``overrides`` applied: ``"batch_size=512,num_samples=101"``.

  Tuples are written ``critic_hidden_sizes=(64,64)`` or ``64x64``; None as ``none``. Unknown fields and values of the
  wrong type raise ``ValueError`` naming the field and what is allowed; so does the config's own validation.
  """
  if not overrides or not overrides.strip():
    return config
  hints = typing.get_type_hints(type(config))
  names = [f.name for f in dataclasses.fields(config)]
  changes = {}
  for item in _split_top_level(overrides):
    if "=" not in item:
      raise ValueError(f"config override {item!r} is not of the form field=value")
    key, value = (s.strip() for s in item.split("=", 1))
    if key not in names:
      close = difflib.get_close_matches(key, names, n=3)
      hint = f" Did you mean {', '.join(close)}?" if close else ""
      raise ValueError(f"unknown config field {key!r} for {type(config).__name__}.{hint} Allowed: {', '.join(names)}")
    changes[key] = _convert(key, value, hints[key])
  return dataclasses.replace(config, **changes)
