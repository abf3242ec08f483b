"""Ray: distributed actors feeding one learner, and sweeps with a failing trial (a local Ray with 2 CPUs)."""
import functools
import json
import os

import numpy as np
import pytest

ray = pytest.importorskip("ray")
# One pytest-xdist worker runs every Ray test (scripts/test.sh: --dist loadgroup): one local Ray cluster at a time.
pytestmark = pytest.mark.xdist_group("ray")

import agents  # noqa: E402
from agents.sdpg import SDPGConfig  # noqa: E402
from sdpg_control.experiments import ExperimentConfig  # noqa: E402
from sdpg_control.experiments import local_ray, sweep  # noqa: E402
from sdpg_control.experiments.distributed import DistributedExperiment  # noqa: E402

TINY = SDPGConfig(batch_size=16, num_samples=5, critic_hidden_sizes=(16, 16), policy_hidden_sizes=(16,))


@pytest.fixture(scope="module", autouse=True)
def ray_cluster():
  local_ray.init(num_cpus=2, runtime_env={"env_vars": {"MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"}})
  yield
  ray.shutdown()


def _config(num_steps, **kw):
  return ExperimentConfig(task="cartpole_balance", agent="sdpg", seed=0, num_steps=num_steps, eval_every=10_000,
                          eval_episodes=1, min_replay_size=50, checkpoint_every=10_000, time_limit=1.0,
                          learner_log_every=10, **kw)


def test_two_actors_feed_the_learner_at_the_configured_ratio_and_survive_a_kill(tmp_path):
  killed = []

  def kill_actor_0_once(experiment):
    if experiment.counter.get("train_steps") >= 300 and not killed:
      killed.append(experiment.counter.get("train_steps"))
      ray.kill(experiment.workers[0])

  # Action repeat 2 (the recipe's until 2026-12-22; 1 today): 0.25 updates per frame are 0.5 updates per insert.
  experiment = DistributedExperiment(_config(900, updates_per_frame=0.25, action_repeat=2), functools.partial(agents.make_builder, "sdpg",
                                     TINY), str(tmp_path / "run"), num_actors=2, chunk_size=25, refresh_every=100,
                                     progress=False, on_chunk=kill_actor_0_once)
  report = experiment.run()
  counts = experiment.counter.get_counts()
  assert counts["train_steps"] >= 900 and report["env_steps"] == counts["train_steps"]
  # Both actors' transitions reached replay, and the two actors act in differently seeded environments.
  assert all(n > 0 for n in experiment.inserts_per_actor), experiment.inserts_per_actor
  assert not np.allclose(experiment.first_observations[0], experiment.first_observations[1])
  # The rate limiter's schedule holds exactly after the last chunk: 0.5 updates per insert after 50 inserts.
  assert counts["learner_steps"] == experiment.limiter.total_updates_due(counts["inserts"])
  assert counts["learner_steps"] == pytest.approx(0.5 * (counts["inserts"] - 49), abs=1)
  # The killed actor was replaced (logged, with a new seed) and training went on past the kill.
  assert killed and experiment.restarts[0] == 1 and experiment.restarts[1] == 0
  rows = (tmp_path / "run" / "actors.csv").read_text().splitlines()
  assert rows[0].startswith("env_steps,actor,restarts,new_seed,error") and len(rows) == 2
  assert counts["train_steps"] > killed[0]
  header = (tmp_path / "run" / "train.csv").read_text().splitlines()[0].split(",")
  assert "actor" in header and "actor_seed" in header


def test_sweep_reports_a_failed_trial_and_finishes_the_others(tmp_path):
  good = sweep.Trial(_config(150), functools.partial(agents.make_builder, "sdpg", TINY),
                     str(tmp_path / "cartpole_balance" / "good"))
  bad = sweep.Trial(dataclass_replace(_config(150), seed=1), functools.partial(agents.make_builder, "no_such_agent"),
                    str(tmp_path / "cartpole_balance" / "bad"))
  results = sweep.run_sweep([good, bad], log=lambda m: None)
  assert results[good.name]["status"] == "trained" and results[good.name]["env_steps"] == 150
  assert results[bad.name]["status"] == "failed" and "unknown agent 'no_such_agent'" in results[bad.name]["error"]
  rows = sweep.summarise([good, bad], str(tmp_path))
  assert len(rows) == 1 and rows[0]["seeds"] == 1
  assert os.path.exists(tmp_path / "summary.md") and os.path.exists(tmp_path / "learning_curves.png")
  # Re-running: the finished trial is skipped without being sent to Ray.
  again = sweep.run_sweep([good], log=lambda m: None)
  assert again[good.name]["status"] == "skipped"
  report = json.loads((tmp_path / "cartpole_balance" / "good" / "eval_report.json").read_text())
  assert report["env_steps"] == 150


def dataclass_replace(config, **changes):
  import dataclasses
  return dataclasses.replace(config, **changes)


def test_ray_workers_run_at_niceness_zero():
  """Ray's default worker niceness 15 starves the trials beside any busy process (local_ray's docstring)."""
  @ray.remote
  def niceness():
    return os.nice(0)

  assert ray.get(niceness.remote()) == 0
