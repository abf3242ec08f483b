"""Opens a launch/run.py run folder at a fixed risk level for a probe script: config, measure, task, env, learner."""
from typing import Any, NamedTuple


class FixedLevelRun(NamedTuple):
  saved: dict          # config.json, upgraded
  agent_config: Any
  builder: Any
  measure: Any         # the run's fixed risk measure
  task: str
  env: Any             # an environment of the run's task, seeded with ``seed``
  spec: Any
  learner: Any         # restored from the latest checkpoint
  checkpoint: str


def open_fixed_level_run(workdir: str, seed: int) -> FixedLevelRun:
  """Raises ValueError, ``agents.runs.RunFolderError`` or ``UnknownTaskError`` with a message naming the problem
  (no run, a conditioned run, no checkpoint); the scripts print it and exit 2."""
  import risk
  from agents import runs
  from sdpg_control import envs, specs

  saved, agent_config, builder = runs.read(workdir or "")
  measure = risk.parse(saved["risk"])
  if isinstance(measure, risk.RiskRange):
    raise ValueError(f"{workdir!r} is a conditioned run ({saved['risk']!r}); pass a fixed-level run")
  task = saved["experiment"]["task"]
  env = envs.make_environment(task, seed)
  spec = specs.make_environment_spec(env)
  learner, checkpoint = runs.restore(workdir, builder, spec, measure)
  return FixedLevelRun(saved, agent_config, builder, measure, task, env, spec, learner, checkpoint)
