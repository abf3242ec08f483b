"""Opens a launch/run.py run folder for a probe script: config, measure, task, env, learner."""
from typing import Any, NamedTuple


class ProbeRun(NamedTuple):
  saved: dict          # config.json, upgraded
  agent_config: Any
  builder: Any
  measure: Any         # the run's risk measure (a RiskRange for a conditioned run, with ``open_run``)
  task: str
  env: Any             # an environment of the run's task, seeded with ``seed`` (no level feature)
  spec: Any            # the learner's spec (one more observation component for a conditioned run)
  learner: Any         # restored from the latest checkpoint
  checkpoint: str


FixedLevelRun = ProbeRun


def open_run(workdir: str, seed: int) -> ProbeRun:
  """A fixed-level or conditioned run. Raises ValueError, ``agents.runs.RunFolderError`` or ``UnknownTaskError`` with
  a message naming the problem (no run, no checkpoint); the scripts print it and exit 2."""
  from agents import runs
  from sdpg_control import conditioning, envs, specs

  saved, agent_config, builder = runs.read(workdir or "")
  measure = runs.measure(saved)
  task = saved["experiment"]["task"]
  env = envs.make_environment(task, seed)
  spec = specs.make_environment_spec(
      conditioning.LevelObservation(env, measure, level=measure.high) if conditioning.is_conditioned(measure) else env)
  learner, checkpoint = runs.restore(workdir, builder, spec, measure)
  return ProbeRun(saved, agent_config, builder, measure, task, env, spec, learner, checkpoint)


def open_fixed_level_run(workdir: str, seed: int) -> ProbeRun:
  """:func:`open_run` for a fixed-level run only: a conditioned run is a ValueError."""
  import risk
  from agents import runs

  saved, _, _ = runs.read(workdir or "")
  if isinstance(risk.parse(saved["risk"]), risk.RiskRange):
    raise ValueError(f"{workdir!r} is a conditioned run ({saved['risk']!r}); pass a fixed-level run")
  return open_run(workdir, seed)
