"""benchmarks/learning.py: the evaluation table and the published-curve interpolation, on a hand-made sweep."""
import csv
import gzip
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import benchmark_modules  # noqa: E402  (pytest puts tests/ on sys.path: no __init__.py there)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_module():
  return benchmark_modules.load("learning.py", "learning_benchmark")


HEADER = ["env_steps", "learner_steps", "episodes", "return_mean", "return_std", "return_min", "return_cvar_0.1"]


def write_run(sweep_dir, task, run, returns):
  """A run folder with an eval.csv at steps 0, 10, 20, ... (thousands) with the given mean returns."""
  os.makedirs(os.path.join(sweep_dir, task, run))
  with open(os.path.join(sweep_dir, task, run, "eval.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(HEADER)
    for k, value in enumerate(returns):
      w.writerow([10_000 * k, 1250 * k, 10, value, 1.0, value - 2, value - 2])
  with open(os.path.join(sweep_dir, task, run, "config.json"), "w") as f:
    json.dump({"task": task}, f)


@pytest.fixture
def sweep(tmp_path):
  sweep_dir = str(tmp_path / "sweep")
  # two sdpg seeds and one d4pg seed on walker_walk; sdpg seed 1 stopped at 10k
  write_run(sweep_dir, "walker_walk", "sdpg_neutral_seed0", [10.0, 30.0, 50.0])
  write_run(sweep_dir, "walker_walk", "sdpg_neutral_seed1", [12.0, 40.0])
  write_run(sweep_dir, "walker_walk", "d4pg_neutral_seed0", [11.0, 20.0, 25.0])
  os.makedirs(os.path.join(sweep_dir, "walker_walk", "not_a_run"))  # ignored: not <agent>_<risk>_seed<k>
  reference = str(tmp_path / "ref.json.gz")
  with gzip.open(reference, "wt") as f:
    json.dump([{"task": "dmc_walker_walk", "method": "d4pg", "seed": 0, "xs": [5000, 15000, 25000], "ys": [0, 100, 300]},
               {"task": "dmc_walker_walk", "method": "d4pg", "seed": 1, "xs": [6000, 14000], "ys": [10, 50]},
               {"task": "dmc_cheetah_run", "method": "d4pg", "seed": 0, "xs": [1000], "ys": [5]}], f)
  return sweep_dir, reference


def test_reference_interpolation_by_hand(sweep):
  learning = load_module()
  ref = learning.load_reference(sweep[1])
  assert sorted(ref) == ["cheetah_run", "walker_walk"]
  # seed 0 at 10k: halfway between (5k, 0) and (15k, 100) -> 50; seed 1 at 10k: halfway between (6k, 10) and (14k, 50)
  # -> 30. Mean 40, sample std sqrt(((50-40)^2 + (30-40)^2) / 1) = 14.142.
  np.testing.assert_allclose(learning.reference_at(ref["walker_walk"], 10_000), [50.0, 30.0])
  assert learning.mean_std([50.0, 30.0]) == pytest.approx((40.0, 14.1421356))
  # at 20k seed 0 gives 200 (halfway 100 -> 300); seed 1's log ended at 14k, 6k before: within the 10k tolerance, so
  # its last value 50 counts. At 30k seed 1 ended 16k before: not counted; seed 0 ended 5k before: 300.
  np.testing.assert_allclose(learning.reference_at(ref["walker_walk"], 20_000), [200.0, 50.0])
  np.testing.assert_allclose(learning.reference_at(ref["walker_walk"], 30_000), [300.0])
  # before any log starts: no seed
  assert len(learning.reference_at(ref["walker_walk"], 1_000)) == 0


def test_budget_table_counts_only_seeds_that_reached_the_budget(sweep):
  learning = load_module()
  rows = learning.read_runs(sweep[0])
  assert len(rows) == 3 + 2 + 3
  table = learning.budget_table(rows, learning.load_reference(sweep[1]), [10_000, 20_000])
  at_10k, at_20k = table
  # 10k: sdpg seeds 30 and 40 -> 35 +- 7.071 (2 seeds); d4pg 20 (1 seed, std 0); published 40 +- 14.142 (2 seeds)
  assert (at_10k["sdpg_mean"], at_10k["sdpg_seeds"]) == (35.0, 2)
  assert at_10k["sdpg_std"] == pytest.approx(7.0710678)
  assert (at_10k["d4pg_mean"], at_10k["d4pg_std"], at_10k["d4pg_seeds"]) == (20.0, 0.0, 1)
  assert at_10k["published_d4pg_mean"] == pytest.approx(40.0)
  # 20k: only sdpg seed 0 got there (50); published (200 + 50) / 2 = 125
  assert (at_20k["sdpg_mean"], at_20k["sdpg_seeds"]) == (50.0, 1)
  assert at_20k["published_d4pg_mean"] == pytest.approx(125.0)
  # area under the curve: the mean over a seed's evaluations at 0 < steps <= budget. At 10k it is the 10k value; at
  # 20k sdpg seed 0 gives (30 + 50) / 2 = 40, d4pg seed 0 (20 + 25) / 2 = 22.5.
  assert (at_10k["sdpg_auc_mean"], at_10k["sdpg_auc_seeds"]) == (35.0, 2)
  assert (at_20k["sdpg_auc_mean"], at_20k["sdpg_auc_seeds"]) == (40.0, 1)
  assert at_20k["d4pg_auc_mean"] == 22.5
  text = learning.markdown(table)
  assert ("| walker_walk | 10k | 20.0 ± 0.0 (1) | 20.0 ± 0.0 (1) | 35.0 ± 7.1 (2) | 35.0 ± 7.1 (2) | "
          "40.0 ± 14.1 (2) |") in text


def test_cli_writes_every_result(sweep, tmp_path):
  out = str(tmp_path / "out")
  os.makedirs(os.path.join(sweep[0], "walker_walk", "sdpg_neutral_seed0", "evaluation"))
  with open(os.path.join(sweep[0], "walker_walk", "sdpg_neutral_seed0", "evaluation", "report.json"), "w") as f:
    json.dump({"policy": {"saturated_action_fraction": 0.5}}, f)
  with open(os.path.join(sweep[0], "walker_walk", "sdpg_neutral_seed0", "meta.json"), "w") as f:
    json.dump({"seconds": 900.0}, f)   # what a peer run writes (benchmarks/peer_learning.py): archived too
  result = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "learning.py"), f"--sweep_dir={sweep[0]}",
                           f"--out_dir={out}", f"--reference={sweep[1]}", "--budgets=10000,30000",
                           "--sac_reference="],
                          capture_output=True, text=True, cwd=ROOT)
  assert result.returncode == 0, result.stderr
  for name in ("evaluations.csv", "budgets.csv", "budgets.md", "learning_curves.png", "meta.json",
               "runs/walker_walk/sdpg_neutral_seed0/config.json",
               "runs/walker_walk/sdpg_neutral_seed0/eval.csv",
               "runs/walker_walk/sdpg_neutral_seed0/evaluation_report.json",
               "runs/walker_walk/sdpg_neutral_seed0/meta.json"):
    assert os.path.exists(os.path.join(out, name)), name
  with open(os.path.join(out, "evaluations.csv")) as f:
    assert len(list(csv.DictReader(f))) == 8
  with open(os.path.join(out, "budgets.md")) as f:
    assert "| walker_walk | 30k | - | - | - | - | 300.0 ± 0.0 (1) |" in f.read()  # nobody reached 30k


def test_runs_still_training_are_left_out_and_named(sweep):
  learning = load_module()
  sweep_dir = sweep[0]
  # d4pg seed 1 asks for 100k frames and has evaluated up to 10k: still training. Seed 2 stopped at 10k as well
  # but has its final report (a finished run with a shorter budget than its config's): it counts.
  for seed in (1, 2):
    write_run(sweep_dir, "walker_walk", f"d4pg_neutral_seed{seed}", [5.0, 15.0])
    with open(os.path.join(sweep_dir, "walker_walk", f"d4pg_neutral_seed{seed}", "config.json"), "w") as f:
      json.dump({"experiment": {"task": "walker_walk", "num_steps": 100_000}}, f)
  with open(os.path.join(sweep_dir, "walker_walk", "d4pg_neutral_seed2", "eval_report.json"), "w") as f:
    json.dump({}, f)
  skipped = []
  rows = learning.read_runs(sweep_dir, skipped=skipped)
  assert skipped == [os.path.join(sweep_dir, "walker_walk", "d4pg_neutral_seed1")]
  assert {(r["agent"], r["seed"]) for r in rows} == {("sdpg", 0), ("sdpg", 1), ("d4pg", 0), ("d4pg", 2)}
  # the fixture's runs have no num_steps in their config (archived copies): finished
  assert len(learning.read_runs(sweep_dir)) == len(rows) + 2   # without a skip list every run is read
  # a peer's folder (benchmarks/peer_learning.py: no config.json) is training until its meta.json, written last
  write_run(sweep_dir, "walker_walk", "sbxtd3_neutral_seed0", [5.0, 15.0])
  peer = os.path.join(sweep_dir, "walker_walk", "sbxtd3_neutral_seed0")
  os.remove(os.path.join(peer, "config.json"))
  skipped = []
  learning.read_runs(sweep_dir, skipped=skipped)
  assert peer in skipped
  with open(os.path.join(peer, "meta.json"), "w") as f:
    json.dump({"algo": "td3", "num_steps": 10_000}, f)   # its evaluations reached 10k: finished
  skipped = []
  rows = learning.read_runs(sweep_dir, skipped=skipped)
  assert peer not in skipped and ("sbxtd3", 0) in {(r["agent"], r["seed"]) for r in rows}


def test_cli_rejects_a_missing_sweep(tmp_path):
  result = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "learning.py"),
                           f"--sweep_dir={tmp_path / 'nothing'}"], capture_output=True, text=True, cwd=ROOT)
  assert result.returncode != 0
  assert "is not a folder" in result.stderr


def test_curve_labels_say_where_the_seed_count_drops():
  label = load_module().seed_count_label
  assert label([0, 100000], [3, 3]) == "3 seeds"
  # seeds 0-1 trained on to 250k, seed 2 stopped at 100k: 3 seeds up to 100k, 2 from 110k on
  assert label([0, 100000, 110000, 250000], [3, 3, 2, 2]) == "3 seeds, 2 after 100k"
  assert label([0, 10000], [1, 1]) == "1 seed"


def test_panels_put_the_tasks_with_most_runs_first():
  learning = load_module()
  rows = [{"task": task, "agent": agent, "risk": "neutral", "seed": seed, "env_steps": step}
          for task, agents, seeds in (("finger_spin", ("d4pg",), (0,)), ("walker_walk", ("d4pg", "sdpg"), (0, 1, 2)),
                                      ("cheetah_run", ("d4pg", "sdpg"), (0, 1, 2)), ("acrobot_swingup", ("d4pg",), (0,)))
          for agent in agents for seed in seeds for step in (0, 10000)]
  # 6 runs each for cheetah_run and walker_walk (by name), then 1 each for acrobot_swingup and finger_spin
  assert learning.panel_order(rows) == ["cheetah_run", "walker_walk", "acrobot_swingup", "finger_spin"]


def test_loop_timing_from_train_csv(sweep):
  learning = load_module()
  path = os.path.join(sweep[0], "walker_walk", "sdpg_neutral_seed0", "train.csv")
  with open(path, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["env_steps", "learner_steps", "update_seconds", "env_seconds", "actor_seconds"])
    w.writerow([1000, 40, 1.0, 0.5, 0.25])
    w.writerow([2000, 100, 2.0, 0.5, 0.25])
  timing = learning.loop_timing(learning.read_runs(sweep[0]))
  # (1.0 + 2.0) s / 100 updates = 30 ms; (0.5 + 0.25) * 2 s / 2000 steps = 0.75 ms. Runs without train.csv are skipped.
  assert list(timing) == ["sdpg"]
  assert timing["sdpg"]["ms_per_update"] == pytest.approx(30.0)
  assert timing["sdpg"]["ms_per_env_step_env_and_acting"] == pytest.approx(0.75)



def test_extra_sweeps_are_labelled_and_the_sac_reference_is_a_column(sweep, tmp_path):
  learning = load_module()
  paper_dir = str(tmp_path / "paper")
  write_run(paper_dir, "walker_walk", "sdpg_neutral_seed0", [5.0, 15.0, 25.0])
  assert learning.parse_sweeps("a", ["paper:b", "c"]) == [("", "a"), ("paper", "b"), ("", "c")]
  rows = learning.read_runs(sweep[0]) + learning.read_runs(paper_dir, "paper")
  sac_csv = tmp_path / "sac.csv"
  # two seeds at 10k frames: 100 and 300 -> 200 +- 141.42
  sac_csv.write_text("task,seed,frames,return\nwalker_walk,0,0,0\nwalker_walk,0,10000,100\n"
                     "walker_walk,1,0,0\nwalker_walk,1,10000,300\n")
  sac = learning.load_sac_reference(str(sac_csv))
  table = learning.budget_table(rows, learning.load_reference(sweep[1]), [10_000], sac)
  assert (table[0]["paper_sdpg_mean"], table[0]["paper_sdpg_seeds"]) == (15.0, 1)
  assert table[0]["published_sac_mean"] == 200.0 and table[0]["published_sac_std"] == pytest.approx(141.4213562)
  assert learning.load_sac_reference(str(tmp_path / "missing.csv")) == {}


def test_ablation_table_against_the_recipe(tmp_path):
  recipe, runs = str(tmp_path / "recipe"), str(tmp_path / "ablations")
  # evaluations at 0, 10k, 20k; budget 20k. recipe sdpg seeds: 50, 70 -> 60; row "slow" sdpg seed 0: 30 -> -30
  write_run(recipe, "walker_walk", "sdpg_neutral_seed0", [0.0, 10.0, 50.0])
  write_run(recipe, "walker_walk", "sdpg_neutral_seed1", [0.0, 20.0, 70.0])
  write_run(os.path.join(runs, "slow"), "walker_walk", "sdpg_neutral_seed0", [0.0, 10.0, 30.0])
  # a row in a sweep it shares (sweep_dir): seed 1 at 80 -> +20
  shared = str(tmp_path / "learning_paper")
  # a row against another row (baseline): "slower" seed 0 at 20 against "slow"'s 30 -> -10
  write_run(os.path.join(runs, "slower"), "walker_walk", "sdpg_neutral_seed0", [0.0, 5.0, 20.0])
  write_run(shared, "walker_walk", "sdpg_neutral_seed1", [0.0, 40.0, 80.0])
  grid = tmp_path / "grid.yaml"
  grid.write_text("tasks: [walker_walk]\nagents: [sdpg, d4pg]\nseeds: [0, 1]\nnum_steps: 20000\n"
                  "rows:\n  slow: {agents: [sdpg], config: 'policy_learning_rate=1e-5'}\n"
                  f"  paper: {{preset: paper, sweep_dir: '{shared}'}}\n"
                  "  slower: {config: 'policy_learning_rate=1e-6', baseline: slow}\n")
  out = tmp_path / "table"
  result = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "ablations.py"), f"--grid={grid}",
                           f"--runs_dir={runs}", f"--recipe_dir={recipe}", f"--table_dir={out}"],
                          capture_output=True, text=True, cwd=ROOT)
  assert result.returncode == 0, result.stderr[-2000:]
  text = (out / "ablations.md").read_text()
  # recipe: 60 +- 14.1 (2 seeds), auc (10 + 50) / 2 = 30 and (20 + 70) / 2 = 45 -> 37.5; row: 30, auc 20, -30
  assert "| recipe | walker_walk | sdpg | 2 | 60.0 ± 14.1 | 37.5 ± 10.6 | +0.0 | recipe |" in text
  assert "| slow | walker_walk | sdpg | 1 | 30.0 ± 0.0 | 20.0 ± 0.0 | -30.0 | recipe |" in text
  # an SDPG-only row has no D4PG line; a row for every agent (and the recipe) has an empty one for an agent not run
  assert "| slow | walker_walk | d4pg |" not in text
  assert "| recipe | walker_walk | d4pg | 0 | - | - | - | recipe |" in text
  assert "| paper | walker_walk | d4pg | 0 | - | - | - | recipe |" in text
  # paper: 80, auc (40 + 80) / 2 = 60, 80 - 60 = +20
  assert "| paper | walker_walk | sdpg | 1 | 80.0 ± 0.0 | 60.0 ± 0.0 | +20.0 | recipe |" in text
  # slower: 20, auc (5 + 20) / 2 = 12.5, 20 - 30 = -10 against slow
  assert "| slower | walker_walk | sdpg | 1 | 20.0 ± 0.0 | 12.5 ± 0.0 | -10.0 | slow |" in text
  assert (out / "runs" / "paper" / "walker_walk" / "sdpg_neutral_seed1" / "eval.csv").exists()
  # the row's runs are archived beside the table and read back once the live sweep is gone
  assert (out / "runs" / "slow" / "walker_walk" / "sdpg_neutral_seed0" / "eval.csv").exists()
  shutil.rmtree(runs)
  again = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "ablations.py"), f"--grid={grid}",
                          f"--runs_dir={runs}", f"--recipe_dir={recipe}", f"--table_dir={out}"],
                         capture_output=True, text=True, cwd=ROOT)
  assert again.returncode == 0, again.stderr[-2000:]
  assert "| slow | walker_walk | sdpg | 1 | 30.0 ± 0.0 | 20.0 ± 0.0 | -30.0 | recipe |" in (out / "ablations.md").read_text()
  # the same seed trained again, still at frame 0 of its 20k: neither tabled nor archived over the finished copy,
  # which is read instead
  write_run(os.path.join(runs, "slow"), "walker_walk", "sdpg_neutral_seed0", [0.0])
  with open(os.path.join(runs, "slow", "walker_walk", "sdpg_neutral_seed0", "config.json"), "w") as f:
    json.dump({"experiment": {"task": "walker_walk", "num_steps": 20_000}}, f)
  third = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "ablations.py"), f"--grid={grid}",
                          f"--runs_dir={runs}", f"--recipe_dir={recipe}", f"--table_dir={out}"],
                         capture_output=True, text=True, cwd=ROOT)
  assert third.returncode == 0, third.stderr[-2000:]
  assert "| slow | walker_walk | sdpg | 1 | 30.0 ± 0.0 | 20.0 ± 0.0 | -30.0 | recipe |" in (out / "ablations.md").read_text()
  with open(out / "runs" / "slow" / "walker_walk" / "sdpg_neutral_seed0" / "eval.csv") as f:
    assert [row["return_mean"] for row in csv.DictReader(f)] == ["0.0", "10.0", "30.0"]
  bad = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "ablations.py"), f"--grid={grid}",
                        f"--runs_dir={runs}", f"--recipe_dir={recipe}", f"--table_dir={out}", "--agents=ddpg"],
                       capture_output=True, text=True, cwd=ROOT)
  assert bad.returncode != 0 and "--agents: unknown agents ['ddpg']; the grid has sdpg, d4pg" in bad.stderr
  grid.write_text(grid.read_text().replace("baseline: slow", "baseline: fast"))
  bad = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "ablations.py"), f"--grid={grid}",
                        f"--runs_dir={runs}", f"--recipe_dir={recipe}", f"--table_dir={out}"],
                       capture_output=True, text=True, cwd=ROOT)
  assert bad.returncode != 0 and "row slower: baseline 'fast' must be 'recipe' or another row" in bad.stderr


def test_option_update_variants_parse_and_bad_ones_are_refused():
  parse = benchmark_modules.load("option_update.py", "option_update").parse_variants
  assert parse("recipe:; twin:num_critics=2,batch_size=8") == {"recipe": "", "twin": "num_critics=2,batch_size=8"}
  with pytest.raises(ValueError, match="name:overrides"):
    parse("recipe")
  with pytest.raises(ValueError, match="repeated"):
    parse("a:;a:num_critics=2")


def test_an_agent_keeps_its_curve_colour_on_every_panel():
  learning = load_module()
  # task a has d4pg only, task b all three: sorted curves d4pg, sbxtd3, sdpg -> C0, C1, C2 on both panels
  rows = [{"task": "a", "agent": "d4pg", "risk": "neutral"}, {"task": "b", "agent": "sdpg", "risk": "neutral"},
          {"task": "b", "agent": "sbxtd3", "risk": "neutral"}, {"task": "b", "agent": "d4pg", "risk": "neutral"}]
  assert learning.curve_colors(rows) == {("d4pg", "neutral"): "C0", ("sbxtd3", "neutral"): "C1",
                                         ("sdpg", "neutral"): "C2"}


def test_update_in_loop_times_only_the_learner_calls():
  """benchmarks/update_in_loop.py: the work between calls is not timed, and a fused call counts as two updates."""
  import time
  update_in_loop = benchmark_modules.load("update_in_loop.py", "update_in_loop")
  spec = update_in_loop.learner_speed.walker_spec()

  class SleepyLearner:
    """2 ms per update, whatever the number of updates per call."""
    updates_per_call, donate_state, calls = 1, False, 0

    def step_many(self, n):
      self.calls += 1
      time.sleep(0.002 * n)

  class Builder:
    learner = SleepyLearner()

    def make_learner(self, *args, **kwargs):
      return self.learner

  for variant, calls in (("idle", 10), ("fused2", 5)):
    builder = Builder()                 # idle: 20 ms of sleep between calls, ten times an update
    timed = update_in_loop.make_timer(variant, builder, spec, None, batch_size=4, idle_ms=20.0)
    builder.learner.calls = 0
    ms = timed(10)
    assert builder.learner.calls == calls
    assert 1.9 < ms < 6.0, (variant, ms)   # about 2 ms per update; 20+ had the idle gap been counted
  assert Builder.learner.donate_state is True and Builder.learner.updates_per_call == 2
