"""The experiment's own settings, and ``key=value`` overrides of any frozen config dataclass."""
import dataclasses
import difflib
import re
import typing
from typing import Any, Optional

from sdpg_control.validation import Check, Choice, Float, Int, Optional as Maybe, Validated, setting


def _known_task(name) -> bool:
  from sdpg_control import envs  # the registry loads the Control Suite: only when a config is checked
  envs.parse_task(name)
  return True


def _risk_spec(text) -> bool:
  import risk
  risk.parse(text)
  return True


@dataclasses.dataclass(frozen=True)
class ExperimentConfig(Validated):
  """Everything about a training run that is not a hyperparameter of the agent.

  Steps are *frames*: raw simulator control steps (1000 per Control Suite episode) whatever the action repeat, as
  the field reports them; an agent step with ``action_repeat = k`` is k frames.
  """
  task: str = setting(dataclasses.MISSING, Check(_known_task, "a registered task name, with optional modifiers "
                                                               "(sdpg_control.envs.all_tasks(), launch/run.py --list_tasks)"))
  """Registered task name (sdpg_control.envs.all_tasks())."""
  agent: str = setting("sdpg", Choice(("sdpg", "d4pg")))
  """Agent name: sdpg or d4pg."""
  risk: str = setting("neutral", Check(_risk_spec, "a risk spec (risk.parse: neutral, cvar0.1, wang-0.75, ...)"))
  """Risk spec of the actor objective (risk.parse)."""
  level_sampling: str = setting("auto", Choice(("auto", "uniform", "log")))
  """For a risk range (``cvar:0.05..1``): how training draws the actor's levels, ``uniform`` on the range, ``log``
  (log-uniform, equal mass per factor of the level; needs a range above 0) or ``auto``: ``log`` for a range above 0,
  else ``uniform`` (measured on point_mass_cliff: the README, issue 17). A fixed measure ignores it.
  Runs saved before the option existed drew uniformly and are read back with ``uniform``."""
  level_feature: str = setting("linear", Choice(("linear", "log")))
  """For a risk range: the scale the level is fed to the networks on (``sdpg_control.conditioning``): ``linear``
  (``2 (level - low) / (high - low) - 1``) or ``log`` (the same on log levels; needs a range above 0). A fixed
  measure ignores it. Runs saved before the option existed are read back with ``linear``."""
  seed: int = setting(0, Int(low=0, high=2 ** 31 - 1))
  """Seeds the environments, the networks, replay sampling, exploration and generator noise."""
  num_steps: int = setting(1_000_000, Int(low=1))
  """Frames of training."""
  eval_every: int = setting(10_000, Int(low=1))
  """Frames between evaluations."""
  eval_episodes: int = setting(10, Int(low=1))
  """Deterministic-policy episodes per evaluation."""
  updates_per_frame: float = setting(1.0, Float(low=0.0, high=64.0, low_open=True))
  """Learner updates per frame (the replay ratio; per agent step it is this times action_repeat)."""
  min_replay_size: Optional[int] = setting(None, Maybe(Int(low=1)))
  """Transitions before learning starts; None takes the agent's config value."""
  checkpoint_every: int = setting(50_000, Int(low=1))
  """Frames between checkpoints (written at the next episode boundary)."""
  keep_checkpoints: int = setting(3, Int(low=1))
  """How many checkpoints to keep."""
  action_repeat: int = setting(1, Int(low=1, high=100))
  """Control steps (frames) each action is held for. 1 (none) by measurement: D4PG learned walker_walk to 944.4 and
  cheetah_run to 426.3 at 100k frames without it, against 696.9 and 312.6 at 2 (benchmarks/results/ablations/); 2 was
  the recipe's value until 2026-12-22."""
  time_limit: Optional[float] = setting(None, Maybe(Float(low=0.0, low_open=True)))
  """Episode length in seconds (None: the task's own, 1000 frames on most tasks)."""
  learner_log_every: int = setting(1000, Int(low=1))
  """Learner updates between rows of learner.csv."""
  updates_per_call: Optional[int] = setting(None, Maybe(Int(low=1, high=1024)))
  """K: the updates due run K per jitted call (``lax.scan`` over K batches; the same updates, on the same batches,
  at the same time). None: the updates due at each update time (updates per agent step x update_period), >= 1."""
  update_period: int = setting(1, Int(low=1, high=1000))
  """P: the learner runs the updates due every P inserted transitions instead of after each (SB3's train_freq with
  gradient_steps = P x updates per agent step). 1 (the default) is the paper's and Acme's schedule; P > 1 changes it
  (the replay ratio stays) so that more updates fuse into one call."""

  @property
  def updates_per_insert(self) -> float:
    """The replay ratio per agent step (per inserted transition): updates_per_frame * action_repeat."""
    return self.updates_per_frame * self.action_repeat

  @property
  def resolved_updates_per_call(self) -> int:
    """``updates_per_call``, or the whole updates due at each update time (at least 1) when it is None."""
    if self.updates_per_call is not None:
      return self.updates_per_call
    return max(1, int(self.updates_per_insert * self.update_period + 1e-9))


PRESETS = {
    # The Control Suite recipe: ExperimentConfig's own defaults (no action repeat, 1 update per frame; the same
    # experiment side as the paper's, the agents' presets differ).
    "control": {f.name: f.default for f in dataclasses.fields(ExperimentConfig)
                if f.name in ("action_repeat", "updates_per_frame")},
    # The SDPG paper's Algorithm 1: no action repeat, one update per environment step.
    "paper": {"action_repeat": 1, "updates_per_frame": 1.0},
}
"""The experiment side of each named preset (the agent side is ``agents.PRESETS``)."""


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


RUN_FORMAT = 2
"""Version of a run folder's ``config.json``: 2 counts steps in frames and states the replay ratio per frame."""

# Fields that run folders of format 1 did not have, with the values that reproduce what those runs did.
_FORMAT_1_AGENT_DEFAULTS = {"pre_tanh_penalty": 0.0, "pre_tanh_bound": 3.0}


# Agent fields added within format 2, with the values that reproduce the runs saved before them (the code before
# a field behaved as this value). A field missing here and from a saved description takes its dataclass default
# (``saved_agent_config``); list every new field anyway (tests/test_launch.py lists the fields that need no entry).
_ADDED_AGENT_FIELDS = {"sdpg": {"action_layer": 2, "target_policy_noise": 0.0, "target_noise_clip": 0.5,
                                "num_critics": 1, "policy_delay": 1, "noise_features": 0, "value_scale": 1.0,
                                "quantile_levels": "rank", "actor_levels": "samples"},
                       "d4pg": {"policy_delay": 1}}


class RunFormatError(ValueError):
  """A run folder that this version cannot read correctly."""


def upgrade_run_description(description: dict, where: str = "run") -> dict:
  """A run's saved description (``config.json``, a checkpoint's copy) in the current format, or RunFormatError.

  Format 1 (before steps counted frames) counted agent steps and stored ``updates_per_step``: with action repeat 1
  those are frames and updates per frame, so it is read as is (its agent config gains the new fields with the values
  that it ran with); with a larger repeat its step counts cannot be read as frames and the folder is refused.
  """
  if description.get("format", 1) == RUN_FORMAT:
    return _with_added_fields(description)
  if description.get("format", 1) != 1:
    raise RunFormatError(f"{where}: run format {description.get('format')!r} is not one this version reads "
                         f"(format {RUN_FORMAT})")
  experiment = dict(description["experiment"])
  if experiment.get("action_repeat", 1) != 1:
    raise RunFormatError(
        f"{where} was written before steps counted frames: its {experiment['num_steps']} steps are agent steps at "
        f"action_repeat={experiment['action_repeat']}, which this version cannot read as frames; retrain it (or "
        "check out a version from before the frames change to read it)")
  experiment["updates_per_frame"] = experiment.pop("updates_per_step", 1.0)
  agent_config = {**_FORMAT_1_AGENT_DEFAULTS, **description["agent_config"]}
  return _with_added_fields({**description, "format": RUN_FORMAT, "experiment": experiment,
                             "agent_config": agent_config})


_ADDED_EXPERIMENT_FIELDS = {"level_sampling": "uniform", "level_feature": "linear"}
"""Experiment fields added since runs were first saved, at the values those runs ran with."""


def _with_added_fields(description: dict) -> dict:
  """The description with the agent and experiment fields added since it was saved, at the values that reproduce
  that run."""
  added = _ADDED_AGENT_FIELDS.get(description.get("agent"), {})
  out = {**description, "agent_config": {**added, **description["agent_config"]}}
  if "experiment" in description:
    out["experiment"] = {**_ADDED_EXPERIMENT_FIELDS, **description["experiment"]}
  return out


def saved_agent_config(config_cls, description: dict):
  """The agent config (a ``config_cls``) of an upgraded run description: JSON lists back to tuples, and a field the
  description lacks at its dataclass default. A field this version does not know raises ``TypeError``."""
  return config_cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in description["agent_config"].items()})


def target_lag_frames(agent_config, experiment: ExperimentConfig) -> Optional[float]:
  """How many frames the target networks lag the online ones: 1 / (tau * updates per frame) for Polyak updates,
  period / updates per frame for periodic copies; None when the agent has neither. The target's speed per frame
  depends on the replay ratio, so a run states it (config.json, the first progress line)."""
  tau = getattr(agent_config, "target_update_tau", None)
  if tau:   # with a policy delay d the Polyak updates run at every d-th update
    return getattr(agent_config, "policy_delay", 1) / (tau * experiment.updates_per_frame)
  period = getattr(agent_config, "target_update_period", None)
  return None if period is None else period / experiment.updates_per_frame
