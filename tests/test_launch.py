"""Command lines and the experiment driver: smoke runs, kill and resume, corrupt checkpoints, bad flags."""
import io
import json
import os
import re
import signal
import struct
import subprocess
import sys
import time
import zipfile

import jax
import numpy as np
import pytest

import agents
import cli_refusals  # noqa: E402  (pytest puts tests/ on sys.path: no __init__.py there)
from agents.d4pg import D4PGConfig
from agents.sdpg import SDPGConfig
import risk
from sdpg_control import checkpointing, conditioning, rendering
from sdpg_control.experiments import Experiment, ExperimentConfig

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = sys.executable
TINY = {"sdpg": "batch_size=16,num_samples=9,critic_hidden_sizes=(16,16),policy_hidden_sizes=(16,16)",
        "d4pg": "batch_size=16,num_atoms=11,critic_hidden_sizes=(16,16),policy_hidden_sizes=(16,16)"}
SMALL_RUN = ["--task=cartpole_balance", "--time_limit=1", "--num_steps=300", "--eval_every=150", "--eval_episodes=2",
             "--min_replay_size=50", "--checkpoint_every=100", "--learner_log_every=50"]


def run(script, *args, cwd, gl="disable"):
  """Runs a launch script; ``gl=None`` leaves MUJOCO_GL unset (evaluate.py --video then picks a renderer)."""
  env = {**os.environ, "MUJOCO_GL": gl, "JAX_PLATFORMS": "cpu"}
  if gl is None:
    env.pop("MUJOCO_GL")
  return subprocess.run([PY, os.path.join(ROOT, "launch", script), *args], cwd=cwd, env=env, capture_output=True,
                        text=True, timeout=300)


@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_run_smoke_and_evaluate(agent, tmp_path):
  workdir = tmp_path / "run"
  result = run("run.py", f"--agent={agent}", "--risk=cvar0.25", f"--config={TINY[agent]}", f"--workdir={workdir}",
               *SMALL_RUN, cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  for name in ("config.json", "train.csv", "eval.csv", "learner.csv", "eval_report.json", "learning_curve.png"):
    assert (workdir / name).exists(), name
  config = json.loads((workdir / "config.json").read_text())
  assert config["agent"] == agent and config["risk"] == "cvar0.25" and config["agent_config"]["batch_size"] == 16
  assert len(os.listdir(workdir / "checkpoints")) == 3  # 100, 200, 300: the last k = 3 kept
  report = json.loads((workdir / "eval_report.json").read_text())
  assert report["env_steps"] == 300 and "cvar_0.1" in report["stats"]
  eval_rows = (workdir / "eval.csv").read_text().strip().splitlines()
  assert len(eval_rows) == 1 + 3  # header, evaluations at 0, 150 and the final one
  result = run("evaluate.py", f"--workdir={workdir}", "--episodes=3", "--critic_samples=50", "--risk=wang-0.5",
               cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  out = workdir / "evaluation"
  report = json.loads((out / "report.json").read_text())
  assert np.isfinite(report["critic"]["w1_predicted_vs_monte_carlo"])
  # cartpole_balance ends by truncation: the rest past the limit carries 0.99^T of the discount (T agent steps).
  assert 0.0 < report["critic"]["tail_factor_mean"] < 1.0
  assert np.isfinite(report["critic"]["monte_carlo_bootstrapped_mean"])
  assert "monte_carlo_bootstrapped_wang-0.5" in report["critic"]
  assert "predicted_wang-0.5" in report["critic"] and report["num_episodes"] == 3
  assert 0.0 <= report["policy"]["saturated_action_fraction"] <= 1.0
  assert (out / "returns_histogram.png").exists() and (out / "critic_vs_monte_carlo.png").exists()
  if agent == "d4pg":  # --video on this headless machine: a renderer chosen automatically, or the fixing command
    result = run("evaluate.py", f"--workdir={workdir}", "--episodes=1", "--video", f"--out={tmp_path / 'video'}",
                 cwd=tmp_path, gl=None)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / "video" / "report.json").exists()
    if rendering.choose_backend() is not None:
      assert (tmp_path / "video" / "video.gif").exists(), result.stderr[-2000:]
    else:
      assert "video skipped" in result.stderr and "apt-get install" in result.stderr
  if agent == "d4pg":  # --resume alone keeps the run's saved settings (num_steps 300): nothing left to train
    result = run("run.py", "--resume", f"--workdir={workdir}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert json.loads((workdir / "eval_report.json").read_text())["env_steps"] == 300


BAD_FLAGS = [
    (["--task=walker_wlak"], "Did you mean: walker_walk"),
    (["--task=walker_walk", "--risk=cvar2"], "out of range"),
    (["--task=walker_walk", "--risk=cvarx"], "malformed number"),
    (["--task=walker_walk", "--config=batch_sise=3"], "unknown config field 'batch_sise'"),
    (["--task=walker_walk", "--config=num_samples=1.5"], "takes an int"),
    (["--task=walker_walk", "--updates_per_frame=1", "--samples_per_insert=32"], "not both"),
    # Every setting is checked before anything is written (the declared rules of sdpg_control.validation):
    (["--task=cartpole_balance", "--config=batch_size=-5,min_replay_size=100"],
     "SDPGConfig.batch_size = -5 is not allowed; allowed: an int >= 1"),
    (["--task=cartpole_balance", "--agent=d4pg", "--config=sigma=-1"],
     "D4PGConfig.sigma = -1.0 is not allowed; allowed: a finite number >= 0"),
    (["--task=cartpole_balance", "--config=batch_size=512,min_replay_size=100"], "min_replay_size >= batch_size"),
    (["--task=cartpole_balance", "--eval_every=0"], "ExperimentConfig.eval_every = 0 is not allowed"),
    (["--task=cartpole_balance", "--updates_per_frame=-1"], "ExperimentConfig.updates_per_frame = -1.0"),
    (["--task=cartpole_balance", "--action_repeat=0"], "ExperimentConfig.action_repeat = 0 is not allowed"),
    (["--resume", "--workdir=nowhere"], "holds no run"),
    (["--task=walker_walk+psh"], "unknown modifier '+psh'"),
    # risk ranges (one actor conditioned on the level):
    (["--task=walker_walk", "--risk=cvar:1..0.05"], "must go from low to high"),
    (["--task=walker_walk", "--risk=cvar:0..1"], "alpha = 0.0 is out of range"),
    (["--task=walker_walk", "--risk=neutral:0..1"], "'neutral' takes no level, so it has no range"),
    (["--task=walker_walk", "--risk=cvar:0.1.."], "malformed high end"),
    (["--task=walker_walk", "--risk=cvar:0.05..1", "--num_actors=2"], "does not work with --num_actors"),
    (["--task=walker_walk+push:rate=1000"], "must lie in [0, 1]"),
    (["--task=walker_walk", "--risk=wang:-1..0", "--level_sampling=log"], "needs a range above 0"),
    (["--task=walker_walk", "--risk=cvar0.1", "--level_sampling=log"], "applies to a risk range"),
    (["--task=walker_walk", "--risk=wang:-1..0", "--level_feature=log"], "level feature 'log' needs a range above 0"),
    (["--task=walker_walk", "--risk=cvar0.1", "--level_feature=log"], "--level_feature=log applies to a risk range"),
]


@pytest.fixture(scope="module")
def bad_flag_results(tmp_path_factory):
  return cli_refusals.run_cases(os.path.join(ROOT, "launch", "run.py"), [args for args, _ in BAD_FLAGS],
                                tmp_path_factory.mktemp("bad_flags"))


@pytest.mark.xdist_group("run_refusals")  # one worker runs the cases, so the fixture's one process serves them all
@pytest.mark.parametrize("case", range(len(BAD_FLAGS)), ids=[" ".join(args) for args, _ in BAD_FLAGS])
def test_bad_flags_fail_before_creating_anything(case, bad_flag_results):
  message, result = BAD_FLAGS[case][1], bad_flag_results[case]
  assert result["code"] == 2, result["stderr"][-2000:]
  assert message in result["stderr"]
  assert result["created"] == []  # nothing created, not even runs/


def test_unknown_agent_is_a_usage_error(tmp_path):
  result = run("run.py", "--task=walker_walk", "--agent=ppo", cwd=tmp_path)
  assert result.returncode != 0 and "sdpg|d4pg" in result.stderr and os.listdir(tmp_path) == []


def test_resuming_a_run_folder_from_before_frames_is_refused_or_read(tmp_path):
  # A format-1 folder (no "format"; steps were agent steps) with action repeat 2 cannot be read as frames.
  old = {"experiment": {"task": "cartpole_balance", "num_steps": 300, "updates_per_step": 1.0, "action_repeat": 2},
         "agent": "sdpg", "agent_config": {}, "risk": "neutral"}
  (tmp_path / "old").mkdir()
  (tmp_path / "old" / "config.json").write_text(json.dumps(old))
  result = run("run.py", "--resume", f"--workdir={tmp_path / 'old'}", cwd=tmp_path)
  assert result.returncode == 2 and "before steps counted frames" in result.stderr
  assert os.listdir(tmp_path / "old") == ["config.json"]
  result = run("evaluate.py", f"--workdir={tmp_path / 'old'}", cwd=tmp_path)
  assert result.returncode == 2 and "before steps counted frames" in result.stderr


def test_workdir_with_another_run_needs_resume(tmp_path):
  (tmp_path / "run").mkdir()
  (tmp_path / "run" / "config.json").write_text("{}")
  result = run("run.py", "--task=walker_walk", f"--workdir={tmp_path / 'run'}", cwd=tmp_path)
  assert result.returncode == 2 and "--resume" in result.stderr
  assert os.listdir(tmp_path / "run") == ["config.json"]


def _experiment(workdir, num_steps, agent="sdpg", task="cartpole_balance", risk_spec="cvar0.5"):
  config = ExperimentConfig(task=task, agent=agent, risk=risk_spec, seed=1, num_steps=num_steps,
                            eval_every=100, eval_episodes=1, min_replay_size=40, checkpoint_every=100,
                            time_limit=1.0, learner_log_every=10)
  agent_config = (SDPGConfig(batch_size=16, num_samples=5, critic_hidden_sizes=(16, 16), policy_hidden_sizes=(16,))
                  if agent == "sdpg" else
                  D4PGConfig(batch_size=16, num_atoms=11, critic_hidden_sizes=(16, 16), policy_hidden_sizes=(16,)))
  return Experiment(config, agents.make_builder(agent, agent_config), str(workdir), progress=False)


# The CI suite keeps one case per agent (SDPG on a risky task with modifiers, D4PG conditioned on a range); the two
# plain cartpole cases run with -m slow (the CI budget: about 30 s each).
@pytest.mark.parametrize("agent, task, risk_spec", [
    pytest.param("sdpg", "cartpole_balance", "cvar0.5", marks=pytest.mark.slow),
    pytest.param("d4pg", "cartpole_balance", "cvar0.5", marks=pytest.mark.slow),
    ("sdpg", "point_mass_risky+push:rate=5+action_noise", "cvar0.5"),
    ("d4pg", "cartpole_balance", "cvar:0.05..1")])
def test_stopped_and_resumed_run_equals_uninterrupted_run(agent, task, risk_spec, tmp_path):
  # The risky task with both modifiers checks that the task's and the wrappers' random states resume too; the risk
  # range, that the training levels (per episode and per replay batch) resume too.
  straight = _experiment(tmp_path / "straight", 300, agent, task, risk_spec)
  straight.run()
  first = _experiment(tmp_path / "resumed", 200, agent, task, risk_spec)  # stops at a checkpoint (an episode boundary)
  first.run()
  second = _experiment(tmp_path / "resumed", 300, agent, task, risk_spec)
  second.restore()
  assert second.counter.get("train_steps") == 200
  second.run()
  for a, b in zip(jax.tree_util.tree_leaves(straight.learner.save()), jax.tree_util.tree_leaves(second.learner.save())):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
  assert straight.counter.get_counts() == second.counter.get_counts()
  train_a = (tmp_path / "straight" / "train.csv").read_text().splitlines()
  train_b = (tmp_path / "resumed" / "train.csv").read_text().splitlines()
  columns = [train_a[0].split(",").index(name) for name in ("episode_return", "risk_events")
             if name in train_a[0].split(",")]
  assert len(columns) == (2 if "risky" in task else 1)
  for column in columns:
    assert [r.split(",")[column] for r in train_a] == [r.split(",")[column] for r in train_b]
  # The evaluations (at 0, 100, 200 and the final one) are neither lost nor repeated across the stop.
  eval_a = (tmp_path / "straight" / "eval.csv").read_text().splitlines()
  eval_b = (tmp_path / "resumed" / "eval.csv").read_text().splitlines()
  assert len(eval_a) == 1 + 4 and eval_a == eval_b


def test_corrupt_checkpoint_gives_a_clear_error_and_keeps_the_previous_one(tmp_path):
  experiment = _experiment(tmp_path / "run", 200)
  experiment.run()
  paths = experiment.checkpointer.paths()
  assert len(paths) == 2
  previous = open(paths[0], "rb").read()
  data = open(paths[-1], "rb").read()
  with open(paths[-1], "wb") as f:  # truncate the newest
    f.write(data[: len(data) // 2])
  resumed = _experiment(tmp_path / "run", 300)
  with pytest.raises(checkpointing.CheckpointError, match="corrupt or truncated"):
    resumed.restore()
  assert open(paths[0], "rb").read() == previous
  resumed.restore(paths[0])  # the previous checkpoint is intact and usable
  assert resumed.counter.get("train_steps") == 100
  # One corrupted byte inside an array: the middle of the largest zip member's data (past its local header, whose
  # fixed part is 30 bytes plus the name and extra fields), so the flip lands in data whatever the file's layout.
  with zipfile.ZipFile(io.BytesIO(data)) as archive:
    member = max(archive.infolist(), key=lambda info: info.file_size)
  name_len, extra_len = struct.unpack("<HH", data[member.header_offset + 26:member.header_offset + 30])
  start = member.header_offset + 30 + name_len + extra_len
  flipped = bytearray(data)
  flipped[start + member.compress_size // 2] ^= 0xFF
  with open(paths[-1], "wb") as f:
    f.write(bytes(flipped))
  with pytest.raises(checkpointing.CheckpointError):
    _experiment(tmp_path / "run", 300).restore()


def test_incompatible_checkpoint(tmp_path):
  _experiment(tmp_path / "run", 100).run()
  other = _experiment(tmp_path / "run", 200, agent="d4pg")
  with pytest.raises(checkpointing.CheckpointError, match="incompatible"):
    other.restore()


def _without_agent_fields(experiment, fields):
  """Makes ``experiment`` describe itself (and so save checkpoints) as code from before ``fields`` existed did."""
  describe = experiment.describe
  def old_describe():
    d = describe()
    return {**d, "agent_config": {k: v for k, v in d["agent_config"].items() if k not in fields}}
  experiment.describe = old_describe


def test_checkpoint_saved_before_a_field_was_added_resumes(tmp_path):
  # A run checkpointed before noise_features and value_scale existed (2026-12-24) resumes: the checkpoint's config is
  # read back as the run folder's is, the missing fields at the values that reproduce it (0 and 1.0, today's too;
  # target_drop, not in _ADDED_AGENT_FIELDS, at its dataclass default 0).
  # The same checkpoint is refused by a run that sets a new field otherwise (value_scale=2 against the 1.0 the old
  # code ran with), naming the field's two values.
  import dataclasses
  first = _experiment(tmp_path / "run", 100)
  _without_agent_fields(first, ("noise_features", "value_scale", "target_drop"))
  first.run()
  assert _experiment(tmp_path / "run", 200).restore().endswith("ckpt_0000000100.npz")
  other = _experiment(tmp_path / "run", 200)
  other.builder = agents.make_builder("sdpg", dataclasses.replace(other.builder.config, value_scale=2.0))
  with pytest.raises(checkpointing.CheckpointError, match=r"incompatible.*'value_scale': 1\.0.*'value_scale': 2\.0"):
    other.restore()


# The agent fields on 2026-12-24 outside config._ADDED_AGENT_FIELDS: those format 2 began with and those added before
# this test whose dataclass default is what the code before them did. A field added from now on goes into
# _ADDED_AGENT_FIELDS, not here.
_UNLISTED_AGENT_FIELDS = {
    "sdpg": {"actor_generators", "batch_size", "critic_hidden_sizes", "critic_learning_rate", "discount",
             "dqda_clipping", "huber_threshold", "max_replay_size", "min_replay_size", "n_step", "network", "noise_dim",
             "noise_layer", "noise_mode", "normalization", "num_samples", "policy_hidden_sizes",
             "policy_learning_rate", "pre_tanh_bound", "pre_tanh_penalty", "sigma", "target_drop",
             "target_update_tau"},
    "d4pg": {"batch_size", "clipped_support_warning", "critic_hidden_sizes", "critic_learning_rate", "discount",
             "dqda_clipping", "max_replay_size", "min_replay_size", "n_step", "network", "num_atoms", "num_critics",
             "policy_hidden_sizes", "policy_learning_rate", "pre_tanh_bound", "pre_tanh_penalty", "sigma",
             "target_update_period", "target_update_tau", "vmax", "vmin"}}


@pytest.mark.parametrize("agent", sorted(agents.AGENTS))
def test_every_added_agent_field_states_the_value_older_runs_ran_with(agent):
  # A field added to an agent's config needs its entry in config._ADDED_AGENT_FIELDS (the value the code before it
  # behaved as), or checkpoints of running sweeps may not resume and old folders read back wrong.
  import dataclasses
  from sdpg_control.experiments import config as experiment_config
  fields = {f.name for f in dataclasses.fields(agents.AGENTS[agent][1])}
  added = set(experiment_config._ADDED_AGENT_FIELDS.get(agent, {}))
  missing = sorted(fields - _UNLISTED_AGENT_FIELDS[agent] - added)
  assert fields == _UNLISTED_AGENT_FIELDS[agent] | added, f"new {agent} fields without an entry in " \
      f"_ADDED_AGENT_FIELDS: {missing}"


def test_checkpoint_of_another_penalty_rule_is_refused(tmp_path):
  """A risky task's rule is recorded with the run; a checkpoint made under another rule (the task was retuned) is
  refused, naming both rules, rather than resumed under today's."""
  from sdpg_control.envs import events, risky
  first = _experiment(tmp_path / "run", 100, task="point_mass_risky")
  first.run()
  assert first.describe()["task_rule"] == {"prob": 0.005, "penalty": -60.0}
  other = _experiment(tmp_path / "run", 200, task="point_mass_risky")
  [task] = [layer for layer in events.event_sources(other.env) if isinstance(layer, risky.RiskyPointMass)]
  task.prob = 0.03
  with pytest.raises(checkpointing.CheckpointError, match=r"penalty rule is \{'penalty': -60.0, 'prob': 0.005\}, "
                                                          r"this run has \{'penalty': -60.0, 'prob': 0.03\}"):
    other.restore()


def test_kill_dash_nine_then_resume(tmp_path):
  workdir = tmp_path / "run"
  args = ["--agent=d4pg", f"--config={TINY['d4pg']}", f"--workdir={workdir}", "--task=cartpole_balance",
          "--time_limit=1", "--num_steps=100000", "--eval_every=100000", "--eval_episodes=1", "--min_replay_size=50",
          "--checkpoint_every=100"]
  env = {**os.environ, "MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"}
  proc = subprocess.Popen([PY, os.path.join(ROOT, "launch", "run.py"), *args], cwd=tmp_path, env=env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
  checkpoints = workdir / "checkpoints"
  deadline = time.time() + 120
  while time.time() < deadline and not (checkpoints.exists() and len(os.listdir(checkpoints)) >= 2):
    time.sleep(0.2)
  proc.send_signal(signal.SIGKILL)
  proc.wait()
  assert checkpoints.exists() and len(os.listdir(checkpoints)) >= 2
  latest = max(int(p[5:15]) for p in os.listdir(checkpoints) if p.startswith("ckpt_") and p.endswith(".npz"))
  result = run("run.py", f"--workdir={workdir}", "--resume", f"--num_steps={latest + 200}", "--eval_every=100000",
               "--eval_episodes=1", "--checkpoint_every=100", cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  assert "resumed from" in result.stderr and f"at {latest} env steps" in result.stderr
  report = json.loads((workdir / "eval_report.json").read_text())
  assert report["env_steps"] == latest + 200


def test_risky_task_run_and_evaluate_report_risk_events(tmp_path):
  workdir = tmp_path / "run"
  result = run("run.py", "--task=point_mass_risky+push:rate=5", f"--config={TINY['sdpg']}", f"--workdir={workdir}",
               "--time_limit=1", "--num_steps=200", "--eval_every=100", "--eval_episodes=2", "--min_replay_size=50",
               cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  assert "risk_events" in (workdir / "train.csv").read_text().splitlines()[0].split(",")
  assert "risk_events_mean" in (workdir / "eval.csv").read_text().splitlines()[0].split(",")
  assert "risk_events_per_episode" in json.loads((workdir / "eval_report.json").read_text())
  result = run("evaluate.py", f"--workdir={workdir}", "--episodes=4", "--critic_samples=20", cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  events = json.loads((workdir / "evaluation" / "report.json").read_text())["risk_events"]
  # 5 pushes per second over 1 s episodes: about 5 per episode (a push lasts 0.1 s = 5 steps and blocks new ones).
  assert events["episodes"] == 4 and events["per_episode_mean"] > 1 and 0 < events["per_step"] < 1
  assert "risky events:" in result.stdout


def test_conditioned_actor_run_evaluate_at_levels_and_refusals(tmp_path):
  workdir = tmp_path / "run"
  result = run("run.py", "--agent=sdpg", "--risk=cvar:0.05..1", "--level_feature=log", f"--config={TINY['sdpg']}",
               f"--workdir={workdir}", *SMALL_RUN, cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  saved = json.loads((workdir / "config.json").read_text())
  assert saved["risk"] == "cvar:0.05..1.0" and saved["experiment"]["level_feature"] == "log"  # the range is stored
  from agents import runs
  from sdpg_control import envs, specs
  saved, _, builder = runs.read(str(workdir))
  measure = runs.measure(saved)
  assert measure.feature_scale == "log"   # what evaluate.py feeds the actor
  # Deployment through the policy API (conditioning.level_policy): the level as an argument gives the actions the
  # evaluation wrapper's observations give.
  env = conditioning.LevelObservation(envs.make_environment(saved["experiment"]["task"], 0), measure, level=0.1)
  spec = specs.make_environment_spec(env)
  learner, _ = runs.restore(str(workdir), builder, spec, measure)
  params = learner.get_variables(["policy"])[0]
  policy = builder.make_policy(spec, evaluation=True)
  o = env.reset().observation
  policy_at = conditioning.level_policy(policy, measure)
  np.testing.assert_allclose(np.asarray(policy_at(params, None, o[:-1], 0.1)), np.asarray(policy(params, None, o)),
                             atol=1e-6)
  # what it feeds: the observation with the level's feature on the run's scale (2 ln(0.1 / 0.05) / ln 20 - 1 =
  # -0.537244; the range's top 1), one level per row of a batch
  echo = conditioning.level_policy(lambda params, key, observation: observation, measure)
  fed = echo(None, None, np.stack([o[:-1], o[:-1]]), [0.1, 1.0])
  assert fed.shape == (2, o.shape[0]) and np.allclose(fed[:, -1], [-0.537244, 1.0], atol=1e-6)
  np.testing.assert_array_equal(fed[:, :-1], np.stack([o[:-1], o[:-1]]))
  with pytest.raises(ValueError, match=re.escape("risk level 0.01 is outside the trained range cvar:0.05..1.0")):
    policy_at(params, None, o[:-1], 0.01)
  result = run("evaluate.py", f"--workdir={workdir}", "--episodes=2", "--critic_samples=20", "--risk=cvar0.1",
               "--risk_levels=0.05,0.5,1", cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  report = json.loads((workdir / "evaluation" / "report.json").read_text())
  assert report["level"] == 0.1 and "predicted_cvar0.1" in report["critic"]
  rows = (workdir / "evaluation" / "risk_levels.csv").read_text().strip().splitlines()
  assert rows[0].startswith("level,return_mean,return_cvar_0.1,risk_events_per_episode,predicted_mean,predicted_risk")
  assert [float(r.split(",")[0]) for r in rows[1:]] == [0.05, 0.5, 1.0]
  assert (workdir / "evaluation" / "risk_levels.png").exists()
  # A refused level exits 2 and writes nothing (the other refusals: test_evaluation_levels_refusals, in-process).
  out = tmp_path / "refused"
  result = run("evaluate.py", f"--workdir={workdir}", "--episodes=1", f"--out={out}", "--risk=cvar0.01", cwd=tmp_path)
  assert result.returncode == 2, result.stderr[-2000:]
  assert "level 0.01 is outside the trained range cvar:0.05..1.0" in result.stderr and not out.exists()
  # Resuming a range run (the levels' random state included) equals an uninterrupted run:
  # test_stopped_and_resumed_run_equals_uninterrupted_run[d4pg-cartpole_balance-cvar:0.05..1]; the CLI's --resume
  # reads the saved risk from config.json for every run (test_run_smoke_and_evaluate[d4pg]).


def test_evaluation_levels_and_refusals():
  """launch/evaluate.py's choice of levels (conditioning.evaluation_levels), and what it refuses with exit 2."""
  trained = risk.parse("cvar:0.05..1")
  assert conditioning.evaluation_levels(trained, None) == (1.0, None, [])         # the range's upper end
  assert conditioning.evaluation_levels(trained, risk.parse("cvar0.1"), ["0.05", "1"]) == (0.1, None, [0.05, 1.0])
  fixed = risk.parse("cvar0.25")
  level, extra, levels = conditioning.evaluation_levels(fixed, risk.parse("wang-0.5"))
  assert level is None and str(extra) == "wang-0.5" and levels == []            # a fixed run reports the extra measure
  for args, message in (((trained, risk.parse("cvar0.01")), "level 0.01 is outside the trained range cvar:0.05..1.0"),
                        ((trained, risk.parse("wang-0.5")), "trained on the range cvar:0.05..1.0"),
                        ((trained, None, ["0.5", "2"]), "level 2.0 is outside the trained range"),
                        ((trained, None, ["x"]), "'x' is not a number"),
                        ((fixed, None, ["0.5"]), "needs a run trained with a risk range")):
    with pytest.raises(ValueError, match=re.escape(message)):
      conditioning.evaluation_levels(*args)


def test_level_sampling_uniform_and_log():
  """conditioning.draw_levels on cvar:0.05..1: the share of levels below 0.1 is (0.1 - 0.05) / 0.95 = 0.0526 uniformly
  and ln(0.1 / 0.05) / ln(1 / 0.05) = 0.6931 / 2.9957 = 0.2314 log-uniformly (20000 draws: a standard error of
  0.0016 and 0.0030, so +-0.01 is over 3 of them)."""
  from sdpg_control import envs, types
  trained = risk.parse("cvar:0.05..1")
  for sampling, share in (("uniform", 0.0526), ("log", 0.2314)):
    levels = conditioning.draw_levels(trained, np.random.default_rng(0), 20000, sampling)
    assert levels.min() >= 0.05 and levels.max() <= 1.0
    assert abs(np.mean(levels < 0.1) - share) < 0.01, (sampling, np.mean(levels < 0.1))
  # relabel: each transition's level in both observations, read back by level_of
  batch = types.Transition(observation=np.zeros((4000, 3), np.float32), action=np.zeros((4000, 1), np.float32),
                           reward=np.zeros(4000, np.float32), discount=np.ones(4000, np.float32),
                           next_observation=np.ones((4000, 3), np.float32))
  out = conditioning.relabel(batch, trained, np.random.default_rng(1), "log")
  level = conditioning.level_of(trained, out.observation)
  assert np.allclose(level, conditioning.level_of(trained, out.next_observation))
  assert np.all(out.observation[:, :2] == 0) and np.all(out.next_observation[:, :2] == 1)
  assert abs(np.mean(level < 0.1) - 0.2314) < 0.02
  # the training wrapper draws a level per episode the same way; a range through 0 cannot be log-uniform
  env = conditioning.LevelObservation(envs.make_environment("cartpole_balance", 0), trained, seed=0, sampling="log")
  draws = []
  for _ in range(400):
    env.reset()
    draws.append(env.level)
  assert 0.15 < np.mean(np.array(draws) < 0.1) < 0.32   # 0.2314 +- 3.5 standard errors (0.021)
  with pytest.raises(ValueError, match=re.escape("needs a range above 0; wang:-1.0..0.0 starts at -1.0")):
    conditioning.draw_levels(risk.parse("wang:-1..0"), np.random.default_rng(0), 3, "log")
  # auto (the default): log-uniform for a range above 0, uniform for one through 0 (and for a fixed measure)
  assert conditioning.resolve_sampling(trained, "auto") == "log"
  assert conditioning.resolve_sampling(risk.parse("wang:-1..0"), "auto") == "uniform"
  assert conditioning.resolve_sampling(risk.parse("cvar0.1"), "auto") == "uniform"
  assert ExperimentConfig(task="cartpole_balance").level_sampling == "auto"
  wang = conditioning.draw_levels(risk.parse("wang:-1..0"), np.random.default_rng(0), 20000, "auto")
  assert abs(np.mean(wang < -0.5) - 0.5) < 0.01   # uniform on [-1, 0]: half below -0.5


def test_a_run_saved_before_level_sampling_resumes_with_uniform_levels():
  # Conditioned runs saved before 2026-12-18 drew their levels uniformly and have no level_sampling: reading one back
  # (run.py --resume, evaluate.py, a checkpoint's copy) gives "uniform", not today's default "auto".
  from sdpg_control.experiments import config as experiment_config
  old = {"format": experiment_config.RUN_FORMAT, "agent": "d4pg", "risk": "cvar:0.05..1", "agent_config": {},
         "experiment": {"task": "point_mass_cliff", "risk": "cvar:0.05..1"}}
  upgraded = experiment_config.upgrade_run_description(old)
  assert upgraded["experiment"]["level_sampling"] == "uniform"
  new = {**old, "experiment": {**old["experiment"], "level_sampling": "log"}}
  assert experiment_config.upgrade_run_description(new)["experiment"]["level_sampling"] == "log"


def test_level_feature_linear_and_log():
  """conditioning.feature on cvar:0.05..1: linear 0.1 -> 2 (0.1 - 0.05) / 0.95 - 1 = -0.894737; log 0.1 ->
  2 ln(2) / ln(20) - 1 = 2 (0.693147) / 2.995732 - 1 = -0.537244, 0.25 -> 2 ln(5) / ln(20) - 1 = 2 (1.609438) /
  2.995732 - 1 = 0.074487, the ends -1 and 1; level_of reads each back (float32 observations)."""
  trained = risk.parse("cvar:0.05..1")
  log = conditioning.encoded(trained, "log")
  assert str(log) == "cvar:0.05..1.0" and log.measure(0.1) == risk.parse("cvar0.1")  # prints and acts as its range
  assert conditioning.encoded(trained) == conditioning.encoded(trained, "linear")
  assert conditioning.encoded(risk.parse("cvar0.1"), "log") == risk.parse("cvar0.1")  # a fixed measure as it is
  assert conditioning.feature(trained, 0.1) == pytest.approx(-0.894737, abs=1e-6)
  levels = np.array([0.05, 0.1, 0.25, 1.0], np.float32)
  f = conditioning.feature(log, levels)
  assert f.dtype == np.float32
  assert np.allclose(f, [-1.0, -0.537244, 0.074487, 1.0], atol=1e-6)
  observation = np.stack([np.zeros(4, np.float32), f], axis=-1)
  assert np.allclose(conditioning.level_of(log, observation), levels, rtol=1e-6)
  assert float(np.max(conditioning.level_of(log, observation))) <= 1.0   # clipped into the range
  # the losses' measure: the level read back on the run's scale
  z = np.tile(np.arange(20, dtype=np.float32), (4, 1))   # samples 0..19: CVaR_alpha = mean of the lowest 20 alpha
  assert np.allclose(conditioning.risk_of_samples(log, z, observation), [0.0, 0.5, 2.0, 9.5], atol=1e-4)
  with pytest.raises(ValueError, match=re.escape("level feature 'log' needs a range above 0; wang:-1.0..0.0 starts")):
    conditioning.encoded(risk.parse("wang:-1..0"), "log")
  with pytest.raises(ValueError, match="level feature 'sqrt' is not one of linear, log"):
    conditioning.encoded(trained, "sqrt")
  # runs saved before the option existed read back as linear; the default is linear
  from sdpg_control.experiments import config as experiment_config
  old = {"format": experiment_config.RUN_FORMAT, "agent": "d4pg", "risk": "cvar:0.05..1", "agent_config": {},
         "experiment": {"task": "point_mass_cliff", "risk": "cvar:0.05..1"}}
  assert experiment_config.upgrade_run_description(old)["experiment"]["level_feature"] == "linear"
  assert ExperimentConfig(task="cartpole_balance").level_feature == "linear"
