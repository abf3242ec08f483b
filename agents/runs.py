"""A finished (or interrupted) run read back from its folder: its description, its agent and its learner at a
checkpoint. ``launch/evaluate.py`` and the benchmarks that replay a trained policy share it.

  saved, agent_config, builder = runs.read(workdir)
  learner, path = runs.restore(workdir, builder, spec, runs.measure(saved))
  policy_params = learner.get_variables(["policy"])[0]

Every problem with the folder (no run, an unreadable description, no or a corrupt checkpoint) is a ``RunFolderError``
whose message names the file and what is wrong.
"""
import json
import os
from typing import Optional, Tuple

import risk
from agents import AGENTS, make_builder
from sdpg_control import checkpointing, conditioning, specs
from sdpg_control.experiments import config as experiment_config
from sdpg_control.experiments.run_experiment import restore_learner


class RunFolderError(ValueError):
  """A run folder that cannot be read back (the message names the file)."""


def read(workdir: str) -> Tuple[dict, object, object]:
  """``(saved description, agent config, builder)`` of the run in ``workdir`` (its ``config.json``)."""
  path = os.path.join(workdir, "config.json")
  if not os.path.exists(path):
    raise RunFolderError(f"{workdir!r} holds no run (no config.json)")
  try:
    with open(path) as f:
      saved = experiment_config.upgrade_run_description(json.load(f), path)
  except (ValueError, KeyError) as e:
    raise RunFolderError(f"{path}: {e}") from None
  if saved.get("agent") not in AGENTS:
    raise RunFolderError(f"{path}: unknown agent {saved.get('agent')!r}; allowed: {', '.join(AGENTS)}")
  _, config_cls = AGENTS[saved["agent"]]
  try:
    agent_config = experiment_config.saved_agent_config(config_cls, saved)
  except (TypeError, ValueError) as e:
    raise RunFolderError(f"{path}: agent config: {e}") from None
  return saved, agent_config, make_builder(saved["agent"], agent_config)


def measure(saved: dict):
  """The risk measure a run (its upgraded description, :func:`read`) trained with: a fixed measure, or a range that
  carries the scale its level was fed on (``conditioning.EncodedRange``)."""
  return conditioning.encoded(risk.parse(saved["risk"]), saved["experiment"]["level_feature"])


def restore(workdir: str, builder, spec: specs.EnvironmentSpec, measure,
            checkpoint: Optional[str] = None) -> Tuple[object, str]:
  """``(learner, checkpoint path)``: a learner for ``spec`` restored from ``checkpoint`` (default: the latest one in
  ``<workdir>/checkpoints``)."""
  path = checkpoint or checkpointing.Checkpointer(os.path.join(workdir, "checkpoints")).latest()
  if path is None:
    raise RunFolderError(f"no checkpoint in {os.path.join(workdir, 'checkpoints')}")
  learner = builder.make_learner(spec, measure, 0, sample=lambda: None)
  try:
    restore_learner(learner, checkpointing.load(path), path)
  except checkpointing.CheckpointError as e:
    raise RunFolderError(str(e)) from None
  return learner, path
