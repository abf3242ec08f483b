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
