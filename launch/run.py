"""Train an agent on a Control Suite task with a risk-aware actor objective, evaluate it, report risk metrics.

  python launch/run.py --task=walker_walk --risk=cvar0.1
  python launch/run.py --task=cartpole_swingup --agent=d4pg --num_steps=20000 --config=batch_size=128
  python launch/run.py --task=walker_walk --preset=paper       # the SDPG paper's settings
  python launch/run.py --workdir=runs/<name> --resume          # continue a stopped or killed run

Steps are frames (raw simulator control steps, 1000 per Control Suite episode) whatever the action repeat.

Every bad flag (unknown task, agent, risk spec or config field; a workdir that holds another run) stops the job
before anything is created, with a message on stderr and exit code 2.
"""
import functools
import json
import os
import sys
import time

from absl import app, flags, logging

FLAGS = flags.FLAGS
flags.DEFINE_string("task", None, "Task name, domain_task (walker_walk, cartpole_swingup, ...). See --list_tasks.")
flags.DEFINE_enum("agent", "sdpg", ["sdpg", "d4pg"], "Agent: sdpg (sample-based critic) or d4pg (categorical critic).")
flags.DEFINE_string("risk", "neutral", "Risk measure of the actor objective: neutral, cvar<alpha>, var<alpha>, "
                    "wang<eta>, pow<eta>, cpw<eta>, meanstd<lambda>, meanvar<lambda>, semidev<lambda>, entropic<beta>; "
                    "or a range of levels, cvar:0.05..1, wang:-1..0, pow:-2..0: one actor conditioned on the level, "
                    "which evaluate.py --risk / --risk_levels then chooses.")
flags.DEFINE_enum("level_sampling", "auto", ["auto", "uniform", "log"], "With a risk range: how training draws the "
                  "actor's levels: uniform on the range, log (log-uniform: as much weight on 0.05-0.1 as on 0.5-1; "
                  "the range must lie above 0), or auto: log for a range above 0 (cvar:0.05..1), else uniform.")
flags.DEFINE_enum("level_feature", "linear", ["linear", "log"], "With a risk range: the scale the level is fed to "
                  "the networks on, linear (2 (level - low) / (high - low) - 1) or log (the same on log levels; the "
                  "range must lie above 0). Saved with the run; evaluate.py reads it back.")
flags.DEFINE_integer("seed", 0, "Random seed (environments, networks, replay, exploration, noise).")
flags.DEFINE_enum("preset", "control", ["control", "paper"], "Named defaults of the agent and the experiment: "
                  "control (the Control Suite recipe: agents/*/README.md) or paper (the SDPG paper's settings). "
                  "--config and the flags below override them.")
flags.DEFINE_integer("num_steps", 1_000_000, "Frames of training (raw simulator steps; the paper: 1e6).")
flags.DEFINE_integer("eval_every", 10_000, "Frames between evaluations.")
flags.DEFINE_integer("eval_episodes", 10, "Deterministic-policy episodes per evaluation.")
flags.DEFINE_float("updates_per_frame", None, "Learner updates per frame (default: the preset's, 1 in both). "
                   "Give this or --samples_per_insert, not both.")
flags.DEFINE_float("samples_per_insert", None, "Acme's replay ratio: sampled transitions per inserted one (per agent "
                   "step); updates_per_frame = samples_per_insert / batch_size / action_repeat.")
flags.DEFINE_integer("min_replay_size", None, "Transitions before learning starts (default: the agent's config).")
flags.DEFINE_string("workdir", None, "Run folder (default: runs/<agent>_<task>_<risk>_seed<seed>_<time>).")
flags.DEFINE_integer("checkpoint_every", 50_000, "Frames between checkpoints (at episode boundaries).")
flags.DEFINE_integer("keep_checkpoints", 3, "How many checkpoints to keep.")
flags.DEFINE_bool("resume", False, "Continue the run in --workdir from its latest checkpoint, with its saved settings "
                  "unless a flag is given again (e.g. a larger --num_steps).")
flags.DEFINE_string("config", "", "Agent config overrides, e.g. batch_size=512,num_samples=101 or "
                    "critic_hidden_sizes=(64,64). Unknown fields and wrong types are rejected.")
flags.DEFINE_integer("action_repeat", None, "Frames each action is held for (default: the preset's, 1 for "
                     "both; the recipe had 2 until 2026-12-22).")
flags.DEFINE_float("time_limit", None, "Episode length in seconds (default: the task's own).")
flags.DEFINE_integer("learner_log_every", 1000, "Learner updates between rows of learner.csv.")
flags.DEFINE_integer("updates_per_call", None, "K: the due updates run K per jitted call (the same updates and "
                     "batches; faster). Default: the updates due at each update time (1 at the recipe, 2 at --action_repeat=2).")
flags.DEFINE_integer("update_period", 1, "P: run the due updates every P inserted transitions instead of after each (the "
                     "replay ratio stays; a schedule change, as SB3's train_freq). Default 1: after every step.")
flags.DEFINE_bool("list_tasks", False, "Print every task name and exit.")
flags.DEFINE_integer("num_actors", 0, "Acting processes on Ray (0: act in this process). Each has its own environment "
                     "and seed and sends transitions to this process, which learns (needs .[distributed]).")
flags.DEFINE_integer("actor_chunk_size", 50, "With --num_actors: agent steps per chunk of transitions sent to the "
                     "learner.")
flags.DEFINE_integer("actor_refresh_every", 1000, "With --num_actors: frames between policy parameter refreshes "
                     "of each actor.")
flags.DEFINE_string("ray_address", None, "With --num_actors: a Ray cluster address (default: a local Ray).")


def fail(message: str) -> None:
  print(f"error: {message}", file=sys.stderr)
  sys.exit(2)


def resolve():
  """Validates every flag before anything is created; returns (experiment config, builder factory, workdir)."""
  import risk
  import agents
  from sdpg_control import conditioning, envs
  from sdpg_control.experiments import ExperimentConfig, override_config
  from sdpg_control.experiments import config as experiment_config

  if FLAGS.task is None and not FLAGS.resume:
    fail("--task is required (e.g. --task=walker_walk); list them with --list_tasks")
  saved = None
  if FLAGS.resume:
    if not FLAGS.workdir:
      fail("--resume needs --workdir=<the run folder>")
    path = os.path.join(FLAGS.workdir, "config.json")
    if not os.path.exists(path):
      fail(f"--resume: {FLAGS.workdir!r} holds no run (no config.json)")
    try:
      with open(path) as f:
        saved = experiment_config.upgrade_run_description(json.load(f), path)
    except (ValueError, KeyError) as e:
      fail(f"--resume: {path}: {e}")
  task = FLAGS.task or saved["experiment"]["task"]
  try:
    envs.make_environment(task, seed=0).close()  # parses the name and checks the modifiers' values
  except envs.UnknownTaskError as e:
    fail(str(e))
  try:
    measure = risk.parse(FLAGS.risk if not saved or FLAGS["risk"].present else saved["risk"])
  except ValueError as e:
    fail(str(e))
  agent = FLAGS.agent if not saved or FLAGS["agent"].present else saved["agent"]
  _, config_cls = agents.AGENTS[agent]
  preset = experiment_config.PRESETS[FLAGS.preset]
  try:
    if saved and saved["agent"] == agent and not FLAGS["preset"].present:
      base = config_cls(**_tuples(saved["agent_config"]))
    else:
      base = agents.PRESETS[agent][FLAGS.preset]
    agent_config = override_config(base, FLAGS.config)
  except (ValueError, TypeError) as e:
    fail(str(e))

  def flag(name):
    """The flag's value; on --resume, the run's saved value unless the flag was given again; else the preset's."""
    if saved and not FLAGS[name].present and name in saved["experiment"]:
      return saved["experiment"][name]
    if FLAGS[name].value is None and name in preset:
      return preset[name]
    return FLAGS[name].value

  action_repeat = flag("action_repeat")
  if FLAGS.updates_per_frame is not None and FLAGS.samples_per_insert is not None:
    fail("give --updates_per_frame or --samples_per_insert, not both")
  if FLAGS.samples_per_insert is not None:
    if not FLAGS.samples_per_insert > 0 or not isinstance(action_repeat, int) or action_repeat < 1:
      fail(f"--samples_per_insert must be > 0 (with --action_repeat >= 1), got {FLAGS.samples_per_insert}")
    updates_per_frame = FLAGS.samples_per_insert / agent_config.batch_size / action_repeat
  else:
    updates_per_frame = flag("updates_per_frame")
  for name, value, low in (("num_actors", FLAGS.num_actors, 0), ("actor_chunk_size", FLAGS.actor_chunk_size, 1),
                           ("actor_refresh_every", FLAGS.actor_refresh_every, 1)):
    if value < low:
      fail(f"--{name} must be >= {low}, got {value}")
  try:
    experiment = ExperimentConfig(
        task=task, agent=agent, risk=str(measure), seed=flag("seed"), num_steps=flag("num_steps"),
        eval_every=flag("eval_every"), eval_episodes=flag("eval_episodes"), updates_per_frame=updates_per_frame,
        min_replay_size=flag("min_replay_size"), checkpoint_every=flag("checkpoint_every"),
        keep_checkpoints=flag("keep_checkpoints"), learner_log_every=flag("learner_log_every"),
        action_repeat=action_repeat, time_limit=flag("time_limit"), updates_per_call=flag("updates_per_call"),
        update_period=flag("update_period"), level_sampling=flag("level_sampling"),
        level_feature=flag("level_feature"))
  except ValueError as e:
    fail(str(e))
  if isinstance(measure, risk.RiskRange):
    try:
      conditioning.check_sampling(measure, experiment.level_sampling)
    except ValueError as e:
      fail(f"--level_sampling={experiment.level_sampling}: {e}")
    try:
      conditioning.check_feature_scale(measure, experiment.level_feature)
    except ValueError as e:
      fail(f"--level_feature={experiment.level_feature}: {e}")
  else:
    for name in ("level_sampling", "level_feature"):
      if getattr(experiment, name) == "log":
        fail(f"--{name}=log applies to a risk range (e.g. --risk=cvar:0.05..1); --risk={measure} is a fixed measure")
  seed = experiment.seed
  workdir = FLAGS.workdir or os.path.join(
      "runs", f"{agent}_{task}_{measure}_seed{seed}_{time.strftime('%Y%m%d-%H%M%S')}")
  if not FLAGS.resume and os.path.exists(os.path.join(workdir, "config.json")):
    fail(f"{workdir!r} already holds a run; pass --resume to continue it, or choose another --workdir")
  if FLAGS.num_actors > 0 and isinstance(measure, risk.RiskRange):
    fail(f"--risk={measure} (a range: one actor conditioned on the level) does not work with --num_actors yet")
  if FLAGS.num_actors > 0:
    try:
      import ray  # noqa: F401
    except ImportError:
      fail("--num_actors needs Ray: pip install -e .[distributed]")
  return experiment, functools.partial(agents.make_builder, agent, agent_config), workdir


def _tuples(d: dict) -> dict:
  return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}


def main(argv):
  if len(argv) > 1:
    fail(f"unexpected arguments {argv[1:]}; flags are written --name=value")
  if FLAGS.list_tasks:
    from sdpg_control import envs
    print("\n".join(envs.all_tasks()))
    return
  experiment_config, builder_factory, workdir = resolve()
  from sdpg_control import checkpointing
  from sdpg_control.experiments import Experiment
  import risk

  if FLAGS.num_actors > 0:
    from sdpg_control.experiments import local_ray
    from sdpg_control.experiments.distributed import DistributedExperiment
    if FLAGS.ray_address:
      local_ray.init(address=FLAGS.ray_address)
    experiment = DistributedExperiment(experiment_config, builder_factory, workdir, FLAGS.num_actors,
                                       FLAGS.actor_chunk_size, FLAGS.actor_refresh_every)
  else:
    experiment = Experiment(experiment_config, builder_factory(), workdir)
  if FLAGS.resume:
    try:
      path = experiment.restore()
    except checkpointing.CheckpointError as e:
      older = experiment.checkpointer.paths()[:-1]
      hint = f"; older checkpoints that may be intact: {', '.join(older)}" if older else ""
      fail(f"{e}{hint}")
    print(f"resumed from {path} at {experiment.counter.get('train_steps')} env steps", file=sys.stderr)
  experiment.write_config()
  print(f"run folder: {workdir}", file=sys.stderr)
  lag = experiment.describe()["target_lag_frames"]
  if lag is not None:
    print(f"target networks lag the online ones by about {lag:.0f} frames at {experiment_config.updates_per_frame:g} "
          "updates per frame", file=sys.stderr)
    if lag > 0.1 * experiment_config.num_steps:
      print(f"warning: that lag is over a tenth of the run ({experiment_config.num_steps} frames): raise "
            "target_update_tau or --updates_per_frame", file=sys.stderr)
  from sdpg_control.experiments.run_experiment import DivergenceError
  try:
    report = experiment.run()
  except DivergenceError as e:
    print(f"error: {e}", file=sys.stderr)
    sys.exit(3)
  print(risk.format_report(report))
  print(f"report: {os.path.join(workdir, 'eval_report.json')}; curve: {os.path.join(workdir, 'learning_curve.png')}")


if __name__ == "__main__":
  logging.set_verbosity(logging.WARNING)
  app.run(main)
