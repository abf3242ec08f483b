"""benchmarks/learning_queue.sh: its usage error, and that a finished run is skipped (the queue is safe to restart)."""
import os
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QUEUE = os.path.join(ROOT, "benchmarks", "learning_queue.sh")


def queue(*args, env=None):
  return subprocess.run(["bash", QUEUE, *args], capture_output=True, text=True, timeout=60,
                        env={**os.environ, **(env or {})})


def test_too_few_arguments_is_a_usage_error():
  result = queue("d4pg", "0")
  assert result.returncode == 2 and "usage:" in result.stderr and "TASK" in result.stderr


def test_finished_runs_are_skipped_without_training(tmp_path):
  for task in ("cartpole_swingup", "reacher_easy"):
    run = tmp_path / task / "d4pg_neutral_seed3"
    run.mkdir(parents=True)
    (run / "eval_report.json").write_text('{"env_steps": 100000}')  # the final report of 100k frames
  result = queue("d4pg", "3", "cartpole_swingup", "reacher_easy", env={"LEARNING_RUNS": str(tmp_path)})
  assert result.returncode == 0, result.stderr
  assert result.stdout.count("skip ") == 2 and "start" not in result.stdout


def test_a_finished_run_without_checkpoints_is_kept_when_more_frames_are_asked(tmp_path):
  run = tmp_path / "cartpole_swingup" / "d4pg_neutral_seed3"
  run.mkdir(parents=True)
  (run / "config.json").write_text("{}")
  (run / "eval_report.json").write_text('{"env_steps": 100000}')  # archived: no checkpoints to extend from
  result = queue("d4pg", "3", "cartpole_swingup", env={"LEARNING_RUNS": str(tmp_path), "LEARNING_STEPS": "250000"})
  assert result.returncode == 0, result.stderr
  assert "no checkpoint to extend from" in result.stderr and "start" not in result.stdout
  assert (run / "eval_report.json").exists() and (run / "config.json").exists()


def test_extra_flags_reach_launch_run(tmp_path):
  # An ablation's flags go to launch/run.py after the queue's own; a bad one is refused there, before training.
  result = queue("d4pg", "3", "cartpole_swingup",
                 env={"LEARNING_RUNS": str(tmp_path), "LEARNING_FLAGS": "--config=no_such_field=1"})
  assert result.returncode != 0
  assert "no_such_field" in result.stderr
  assert not (tmp_path / "cartpole_swingup" / "d4pg_neutral_seed3" / "eval.csv").exists()
