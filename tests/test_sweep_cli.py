"""launch/sweep.py end to end: a tiny sweep of two trials on a local Ray, the summary, and a re-run that skips them."""
import json
import os
import subprocess
import sys

import pytest

import cli_refusals  # noqa: E402  (pytest puts tests/ on sys.path: no __init__.py there)

pytest.importorskip("ray")
# One pytest-xdist worker runs every Ray test (scripts/test.sh: --dist loadgroup): one local Ray cluster at a time.
pytestmark = pytest.mark.xdist_group("ray")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = "batch_size=16,num_samples=9,critic_hidden_sizes=(16,16),policy_hidden_sizes=(16,16)"
ARGS = ["--tasks=cartpole_balance", "--risks=neutral,cvar0.5", "--seeds=0", "--num_steps=200", "--eval_every=100",
        "--eval_episodes=2", "--time_limit=1", "--min_replay_size=50", "--checkpoint_every=100", f"--config={TINY}",
        "--num_cpus=2"]


def sweep(*args, cwd):
  env = {**os.environ, "MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"}
  return subprocess.run([sys.executable, os.path.join(ROOT, "launch", "sweep.py"), *args], cwd=cwd, env=env,
                        capture_output=True, text=True, timeout=600)


def test_tiny_sweep_completes_summarises_and_skips_on_rerun(tmp_path):
  sweep_dir = tmp_path / "sweep"
  result = sweep(f"--sweep_dir={sweep_dir}", *ARGS, cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  for risk_spec in ("neutral", "cvar0.5"):
    run = sweep_dir / "cartpole_balance" / f"sdpg_{risk_spec}_seed0"
    assert json.loads((run / "eval_report.json").read_text())["env_steps"] == 200
    assert (run / "config.json").exists() and (run / "eval.csv").exists()
  summary = (sweep_dir / "summary.md").read_text()
  assert "| cartpole_balance | sdpg | neutral | 1 | 200 |" in summary and "cvar0.5" in summary
  assert (sweep_dir / "summary.csv").exists() and (sweep_dir / "learning_curves.png").exists()
  status = json.loads((sweep_dir / "sweep_status.json").read_text())
  assert {s["status"] for s in status.values()} == {"trained"}
  again = sweep(f"--sweep_dir={sweep_dir}", *ARGS, cwd=tmp_path)
  assert again.returncode == 0, again.stderr[-3000:]
  assert again.stderr.count("skip ") == 2
  assert {s["status"] for s in json.loads((sweep_dir / "sweep_status.json").read_text()).values()} == {"skipped"}


BAD_SWEEPS = [
    (["--tasks=walker_wlak"], "Did you mean: walker_walk"),
    (["--tasks=walker_walk", "--agents=ppo"], "unknown agent 'ppo'"),
    (["--tasks=walker_walk", "--config=batch_sise=3"], "unknown config field 'batch_sise'"),
    (["--grid=missing.json"], "no file"),
    (["--tasks=walker_walk", "--config=batch_size=-5"], "SDPGConfig.batch_size = -5 is not allowed"),
    (["--tasks=walker_walk", "--eval_every=0"], "ExperimentConfig.eval_every = 0 is not allowed"),
    (["--tasks=walker_walk", "--preset=fast"], "preset 'fast' is not one of control, paper"),
    (["--tasks=walker_walk", "--update_period=0"], "ExperimentConfig.update_period = 0 is not allowed"),
]
# grid files (written by the fixture): read (YAML), then cvar7 rejected; an unknown key
GRIDS = {"bad_risk.yaml": ("tasks: [walker_walk]\nrisks: [neutral, cvar7]\n", "'cvar7': alpha = 7.0 is out of range"),
         "bad_key.yaml": ("tasks: [walker_walk]\nriskz: [cvar0.1]\n", "unknown keys ['riskz']")}


@pytest.fixture(scope="module")
def sweep_refusals(tmp_path_factory):
  """Every bad command line through sweep.py's checks in one process (tests/cli_refusals.py)."""
  folder = tmp_path_factory.mktemp("bad_sweeps")
  cases = [[f"--sweep_dir={folder / 'sweep'}", *args] for args, _ in BAD_SWEEPS]
  for name, (text, _) in GRIDS.items():
    (folder / name).write_text(text)
    cases.append([f"--sweep_dir={folder / 'sweep'}", f"--grid={folder / name}"])
  return cli_refusals.run_cases(os.path.join(ROOT, "launch", "sweep.py"), cases, folder), folder


@pytest.mark.parametrize("case", range(len(BAD_SWEEPS) + len(GRIDS)),
                         ids=[" ".join(args) for args, _ in BAD_SWEEPS] + list(GRIDS))
def test_bad_sweeps_fail_before_creating_anything(case, sweep_refusals):
  results, folder = sweep_refusals
  message = (BAD_SWEEPS + list(GRIDS.values()))[case][1]
  assert results[case]["code"] == 2, results[case]["stderr"][-2000:]
  assert message in results[case]["stderr"]
  assert results[case]["created"] == [] and not (folder / "sweep").exists()


@pytest.mark.slow
def test_sweep_of_two_tasks_two_risks_two_seeds(tmp_path):
  """The issue's small end-to-end sweep: 2 tasks x 2 risk specs x 2 seeds (8 trials), a few hundred steps each."""
  sweep_dir = tmp_path / "sweep"
  args = [a for a in ARGS if not a.startswith(("--tasks", "--seeds"))]
  result = sweep(f"--sweep_dir={sweep_dir}", "--tasks=cartpole_balance,point_mass_risky", "--seeds=0,1", *args,
                 cwd=tmp_path)
  assert result.returncode == 0, result.stderr[-3000:]
  rows = (sweep_dir / "summary.csv").read_text().strip().splitlines()
  assert len(rows) == 1 + 4  # header, 2 tasks x 2 risk specs
  assert all(",2,200," in row for row in rows[1:])  # 2 seeds, 200 env steps each


def test_a_run_that_died_before_its_first_checkpoint_is_discarded_and_one_with_a_checkpoint_kept(tmp_path):
  from sdpg_control.experiments import sweep as sweeps
  died, kept = tmp_path / "died", tmp_path / "kept"
  for folder in (died, kept):
    folder.mkdir()
    (folder / "config.json").write_text("{}")  # what launch/run.py writes first; it refuses such a folder without --resume
  (kept / "checkpoints").mkdir()
  (kept / "checkpoints" / "ckpt_00010000.npz").write_bytes(b"x")
  assert sweeps.discard_unresumable(str(died)) and not died.exists()
  assert not sweeps.discard_unresumable(str(kept)) and (kept / "config.json").exists()
  assert not sweeps.discard_unresumable(str(tmp_path / "never_started"))


def test_a_finished_run_without_checkpoints_is_never_discarded(tmp_path):
  # A run archived without its checkpoints, then asked for more frames (100k -> 250k): "new" to the sweep, but its
  # results must survive.
  from sdpg_control.experiments import sweep as sweeps
  done = tmp_path / "done"
  done.mkdir()
  (done / "config.json").write_text("{}")
  (done / "eval_report.json").write_text('{"env_steps": 100000}')
  assert sweeps.workdir_state(str(done), 250000) == "short"
  assert not sweeps.discard_unresumable(str(done)) and (done / "eval_report.json").exists()


def test_a_trial_on_a_short_finished_run_is_refused_not_trained_over(tmp_path):
  # A sweep asked for more frames than an archived run (no checkpoint) has: training there would mix two runs' CSVs.
  import pytest
  from sdpg_control.experiments import ExperimentConfig
  from sdpg_control.experiments import sweep as sweeps
  done = tmp_path / "done"
  done.mkdir()
  (done / "eval_report.json").write_text('{"env_steps": 100000}')
  config = ExperimentConfig(task="cartpole_balance", agent="sdpg", seed=0, num_steps=250000)
  trial = sweeps.Trial(config, lambda: pytest.fail("no builder may be made for a refused trial"), str(done))
  with pytest.raises(ValueError, match="finished at 100000 frames and has no checkpoint to extend to 250000"):
    sweeps.run_trial(trial)
  assert sorted(os.listdir(done)) == ["eval_report.json"]
