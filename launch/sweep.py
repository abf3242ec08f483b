"""A sweep of training runs on Ray: tasks x agents x risk specs x seeds, one Ray task (one CPU) per run.

  python launch/sweep.py --sweep_dir=runs/sweep --tasks=cartpole_swingup,walker_walk --risks=neutral,cvar0.1 \
      --seeds=0,1 --num_steps=20000
  python launch/sweep.py --sweep_dir=runs/sweep --grid=grid.json          # the same, from a JSON or YAML file
  python launch/sweep.py --sweep_dir=runs/sweep ... --address=auto        # on a running Ray cluster

The grid file holds any of the keys ``tasks, agents, risks, seeds, preset, num_steps, eval_every, eval_episodes,
updates_per_frame, update_period, min_replay_size, checkpoint_every, time_limit, action_repeat`` and ``config`` (a ``--config``
string, or a mapping from agent name to one); flags given on the command line override it. Steps are frames (raw
simulator steps) whatever the action repeat; ``preset`` (control or paper, as ``launch/run.py --preset``) gives the
agents' configs and the action repeat and replay ratio that ``config`` and the other keys do not set. Re-running the same command skips
finished trials and resumes interrupted ones from their checkpoints; a failed trial is reported and the others go on.
At the end: ``<sweep_dir>/summary.{csv,md}``, ``learning_curves.png`` and ``sweep_status.json``. Every bad value
(unknown task, agent, risk spec, config field or out-of-range setting of any trial) stops the sweep before anything
is created, with exit code 2.
"""
import functools
import json
import os
import sys
import time

from absl import app, flags, logging

FLAGS = flags.FLAGS
flags.DEFINE_string("sweep_dir", None, "Where the trials' run folders and the summary go.")
flags.DEFINE_string("grid", None, "A JSON or YAML file with the grid (see the module docstring).")
flags.DEFINE_list("tasks", None, "Tasks (default: the grid file's).")
flags.DEFINE_list("agents", None, "Agents: sdpg, d4pg (default: sdpg).")
flags.DEFINE_list("risks", None, "Risk specs (default: neutral).")
flags.DEFINE_list("seeds", None, "Seeds (default: 0).")
flags.DEFINE_string("preset", None, "Named defaults: control (the Control Suite recipe, default) or paper.")
flags.DEFINE_integer("num_steps", None, "Frames per trial (default 100000).")
flags.DEFINE_integer("eval_every", None, "Frames between evaluations (default 10000).")
flags.DEFINE_integer("eval_episodes", None, "Episodes per evaluation (default 10).")
flags.DEFINE_float("updates_per_frame", None, "Learner updates per frame (default: the preset's).")
flags.DEFINE_integer("update_period", None, "P: the due updates run every P agent steps, fused in one call "
                     "(default 1: after every step; launch/run.py --update_period).")
flags.DEFINE_integer("min_replay_size", None, "Transitions before learning starts (default: the agent's).")
flags.DEFINE_integer("checkpoint_every", None, "Frames between checkpoints (default 10000).")
flags.DEFINE_float("time_limit", None, "Episode length in seconds (default: the task's own).")
flags.DEFINE_integer("action_repeat", None, "Frames each action is held for (default: the preset's).")
flags.DEFINE_string("config", None, "Agent config overrides applied to every agent, e.g. batch_size=128.")
flags.DEFINE_string("address", None, "Ray cluster address (e.g. auto); default: a local Ray on this machine.")
flags.DEFINE_integer("num_cpus", None, "CPUs of the local Ray (default: all); trials run this many at a time.")

DEFAULTS = {"agents": ["sdpg"], "risks": ["neutral"], "seeds": [0], "preset": "control", "num_steps": 100_000,
            "eval_every": 10_000, "eval_episodes": 10, "updates_per_frame": None, "update_period": 1, "min_replay_size": None,
            "checkpoint_every": 10_000, "time_limit": None, "action_repeat": None, "config": ""}
KEYS = ["tasks"] + list(DEFAULTS)


def fail(message: str) -> None:
  print(f"error: {message}", file=sys.stderr)
  sys.exit(2)


def load_grid(path: str) -> dict:
  if not os.path.exists(path):
    fail(f"--grid: no file {path!r}")
  with open(path) as f:
    text = f.read()
  try:
    if path.endswith((".yaml", ".yml")):
      import yaml
      grid = yaml.safe_load(text)
    else:
      grid = json.loads(text)
  except Exception as e:  # JSON or YAML syntax error
    fail(f"--grid: {path!r} does not parse: {e}")
  if not isinstance(grid, dict):
    fail(f"--grid: {path!r} must hold a mapping, got {type(grid).__name__}")
  unknown = sorted(set(grid) - set(KEYS))
  if unknown:
    fail(f"--grid: unknown keys {unknown}; allowed: {', '.join(KEYS)}")
  return grid


def resolve():
  """Validates the whole grid before anything is created; returns the trials."""
  import agents
  import risk
  from sdpg_control import envs
  from sdpg_control.experiments import ExperimentConfig, override_config
  from sdpg_control.experiments import config as experiment_config
  from sdpg_control.experiments.sweep import Trial, trial_dir

  if not FLAGS.sweep_dir:
    fail("--sweep_dir is required")
  grid = dict(DEFAULTS)
  if FLAGS.grid:
    grid.update(load_grid(FLAGS.grid))
  for key in KEYS:
    if FLAGS[key].present:
      grid[key] = FLAGS[key].value
  if not grid.get("tasks"):
    fail("no tasks: give --tasks or a grid file with tasks")
  as_list = lambda v: v if isinstance(v, list) else [v]
  tasks, agent_names, risks = as_list(grid["tasks"]), as_list(grid["agents"]), as_list(grid["risks"])
  try:
    seeds = [int(s) for s in as_list(grid["seeds"])]
  except (TypeError, ValueError):
    fail(f"seeds must be integers, got {grid['seeds']!r}")
  for task in tasks:
    try:
      envs.make_environment(task, seed=0).close()
    except envs.UnknownTaskError as e:
      fail(str(e))
  measures = []
  for spec in risks:
    try:
      measures.append(str(risk.parse(str(spec))))
    except ValueError as e:
      fail(str(e))
  preset_name = grid["preset"]
  if preset_name not in experiment_config.PRESETS:
    fail(f"preset {preset_name!r} is not one of {', '.join(experiment_config.PRESETS)}")
  preset = experiment_config.PRESETS[preset_name]
  for key in ("updates_per_frame", "action_repeat"):
    if grid[key] is None:
      grid[key] = preset[key]
  configs = {}
  for name in agent_names:
    if name not in agents.AGENTS:
      fail(f"unknown agent {name!r}; allowed: {', '.join(agents.AGENTS)}")
    overrides = grid["config"].get(name, "") if isinstance(grid["config"], dict) else grid["config"]
    try:
      configs[name] = override_config(agents.PRESETS[name][preset_name], overrides or "")
    except ValueError as e:
      fail(f"config of {name}: {e}")
  trials = []
  # Seed-major order: Ray starts trials in this order, so a sweep stopped part-way has every task x agent x risk at
  # its first seeds rather than every seed of the first task.
  for seed in seeds:
    for task in tasks:
      for name in agent_names:
        for measure in measures:
          try:
            experiment = ExperimentConfig(
                task=task, agent=name, risk=measure, seed=seed, num_steps=grid["num_steps"],
                eval_every=grid["eval_every"], eval_episodes=grid["eval_episodes"],
                updates_per_frame=grid["updates_per_frame"], update_period=grid["update_period"],
                min_replay_size=grid["min_replay_size"],
                checkpoint_every=grid["checkpoint_every"], action_repeat=grid["action_repeat"],
                time_limit=grid["time_limit"])
          except ValueError as e:
            fail(f"trial {task} {name} {measure} seed {seed}: {e}")
          trials.append(Trial(experiment, functools.partial(agents.make_builder, name, configs[name]),
                              trial_dir(FLAGS.sweep_dir, experiment)))
  return trials


def main(argv):
  if len(argv) > 1:
    fail(f"unexpected arguments {argv[1:]}; flags are written --name=value")
  trials = resolve()
  from sdpg_control.experiments import sweep
  start = time.time()
  log = lambda message: print(f"[{time.time() - start:7.0f} s] {message}", file=sys.stderr, flush=True)
  log(f"{len(trials)} trials in {FLAGS.sweep_dir}")
  results = sweep.run_sweep(trials, address=FLAGS.address, num_cpus=FLAGS.num_cpus, log=log)
  os.makedirs(FLAGS.sweep_dir, exist_ok=True)
  status = {t.name: results.get(t.name, {"status": "not run"}) for t in trials}
  sweep.atomic_write(os.path.join(FLAGS.sweep_dir, "sweep_status.json"), json.dumps(status, indent=2))
  rows = sweep.summarise(trials, FLAGS.sweep_dir)
  if rows:
    with open(os.path.join(FLAGS.sweep_dir, "summary.md")) as f:
      print(f.read())
  failed = [name for name, r in status.items() if r["status"] == "failed"]
  for name in failed:
    print(f"failed: {name}: {status[name]['error']}", file=sys.stderr)
  print(f"summary: {os.path.join(FLAGS.sweep_dir, 'summary.md')}; status: "
        f"{os.path.join(FLAGS.sweep_dir, 'sweep_status.json')}")
  if failed:
    sys.exit(1)


if __name__ == "__main__":
  logging.set_verbosity(logging.WARNING)
  app.run(main)
