"""benchmarks/tradeoff_stats.py (risk_tradeoff.py's statistics): the paired bootstrap of risk-averse minus neutral,
the comparison rows and the per-level rows of a conditioned run."""
import re

import numpy as np
import pytest

import benchmark_modules  # noqa: E402  (pytest puts tests/ on sys.path: no __init__.py there)


def load_module():
  """benchmarks/tradeoff_stats.py (it defines no flags, so it loads beside the other benchmarks)."""
  return benchmark_modules.load("tradeoff_stats.py", "tradeoff_stats")


def test_paired_bootstrap_by_hand():
  boot = load_module().paired_bootstrap
  # Two seeds with differences 0 and 4: a resample of 2 seeds has mean 0 (both 0: p 1/4), 2 (p 1/2) or 4 (p 1/4),
  # so the 2.5% quantile is 0 and the 97.5% quantile 4, and the mean is (0 + 4) / 2 = 2.
  assert boot([0.0, 4.0], num_resamples=20000) == (2.0, 0.0, 4.0)
  # Equal differences have no spread: (2, 2, 2); one seed too.
  assert boot([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0)
  assert boot([-1.5]) == (-1.5, -1.5, -1.5)
  # Five seeds 1..5: mean 3, interval inside [1, 5] and around 3 (resample means have std sqrt(2 / 5) = 0.63).
  mean, low, high = boot([1.0, 2.0, 3.0, 4.0, 5.0])
  assert mean == 3.0 and 1.0 <= low < 2.2 and 3.8 < high <= 5.0
  with pytest.raises(ValueError, match="non-empty"):
    boot([])


def _row(task, agent, risk, seed, mean, cvar, events):
  return {"task": task, "agent": agent, "risk": risk, "seed": seed, "return_mean": mean, "return_cvar_0.1": cvar,
          "risk_events_per_episode": events}


def test_compare_pairs_seeds_and_flags_intervals_that_exclude_zero():
  module = load_module()
  rows = [_row("pm", "sdpg", "neutral", s, 350.0 + s, 300.0, 0.7) for s in range(3)]
  # cvar0.1: mean 10 lower in every seed, CVaR 20 higher, events 0.5 fewer; seed 3 has no neutral run (not paired).
  rows += [_row("pm", "sdpg", "cvar0.1", s, 340.0 + s, 320.0, 0.2) for s in range(4)]
  table = {c["metric"]: c for c in module.compare(rows, "neutral", num_resamples=1000)}
  assert set(table) == {"return_mean", "return_cvar_0.1", "risk_events_per_episode"}
  assert table["return_mean"]["seeds"] == 3
  assert table["return_mean"]["difference"] == pytest.approx(-10.0)        # (340 - 350) in each paired seed
  assert (table["return_mean"]["ci_low"], table["return_mean"]["ci_high"]) == pytest.approx((-10.0, -10.0))
  assert table["return_cvar_0.1"]["difference"] == pytest.approx(20.0) and table["return_cvar_0.1"]["excludes_zero"]
  assert table["risk_events_per_episode"]["difference"] == pytest.approx(-0.5)
  assert table["return_mean"]["baseline_mean"] == pytest.approx(351.0)     # (350 + 351 + 352) / 3
  # A difference of +1 and -1 over two seeds: interval [-1, 1] contains 0.
  rows = [_row("pm", "d4pg", "neutral", 0, 0.0, 0.0, 0.0), _row("pm", "d4pg", "neutral", 1, 0.0, 0.0, 0.0),
          _row("pm", "d4pg", "wang-0.75", 0, 1.0, 1.0, 0.0), _row("pm", "d4pg", "wang-0.75", 1, -1.0, -1.0, 0.0)]
  entry = module.compare(rows, num_resamples=4000)[0]
  assert (entry["ci_low"], entry["ci_high"]) == (-1.0, 1.0) and not entry["excludes_zero"]
  assert "[-1.00, +1.00]" in module.comparison_markdown([entry])
  # Two seeds that agree (+1, +2): the "interval" [1, 2] is their range; below 3 seeds nothing is marked.
  rows[2:] = [_row("pm", "d4pg", "wang-0.75", 0, 1.0, 1.0, 0.0), _row("pm", "d4pg", "wang-0.75", 1, 2.0, 2.0, 0.0)]
  entry = module.compare(rows, num_resamples=4000)[0]
  assert (entry["ci_low"], entry["ci_high"]) == (1.0, 2.0) and not entry["excludes_zero"]
  assert "+1.50 |" in module.comparison_markdown([entry])
  # Within a task the risks come in the order the rows first show them (the sweep's --risks), whatever the hashing.
  rows = [_row("pm", "d4pg", r, s, 0.0, 0.0, 0.0) for r in ("wang-0.75", "neutral", "cvar0.1", "cvar0.5")
          for s in range(2)]
  order = [c["risk"] for c in module.compare(rows, num_resamples=100)][::3]   # three metrics per risk
  assert order == ["wang-0.75", "cvar0.1", "cvar0.5"]


def test_a_conditioned_run_gives_one_row_per_level(tmp_path):
  module = load_module()
  (tmp_path / "evaluation").mkdir()
  (tmp_path / "eval_report.json").write_text('{"env_steps": 3000}')
  (tmp_path / "evaluation" / "report.json").write_text('{"num_episodes": 100, "level": 0.1}')
  (tmp_path / "evaluation" / "risk_levels.csv").write_text(
      "level,return_mean,return_cvar_0.1,risk_events_per_episode,predicted_mean,predicted_risk,"
      "monte_carlo_discounted_mean,monte_carlo_risk\n"
      "0.1,330.0,320.0,0.0,80.0,70.0,79.0,75.0\n1.0,348.0,310.0,0.7,83.0,83.0,83.5,83.5\n")
  rows = module.collect("point_mass_risky", "sdpg", "cvar:0.05..1", 2, str(tmp_path))
  assert [r["risk"] for r in rows] == ["cvar:0.05..1@0.1", "cvar:0.05..1@1"]
  assert rows[0]["return_cvar_0.1"] == 320.0 and rows[1]["risk_events_per_episode"] == 0.7
  assert rows[0]["env_steps"] == 3000 and rows[0]["seed"] == 2
  # the critic columns are CVaR-0.1's: filled at level 0.1 of a CVaR range only
  assert rows[0]["critic_predicted_cvar_0.1"] == 70.0 and np.isnan(rows[1]["critic_predicted_cvar_0.1"])
  # a risk_levels.csv from before the bootstrapped Monte-Carlo column: nan, not an error
  assert np.isnan(rows[0]["monte_carlo_bootstrapped_cvar_0.1"])
  assert module.level_spec("cvar:0.05..1", "0.25") == "cvar0.25" and module.is_range("wang:-1..0")
  assert not module.is_range("wang-0.75")
  assert module.split_sampling("cvar:0.05..1~log") == ("cvar:0.05..1", "log")
  assert module.per_task(["r"], ["a", "b"], "--runs") == ["r", "r"]
  assert module.per_task(["r", "s"], ["a", "b"], "--runs") == ["r", "s"]
  with pytest.raises(ValueError, match="--runs has 2 values for 3 tasks; give one, or one per task"):
    module.per_task(["r", "s"], ["a", "b", "c"], "--runs")
  assert module.split_sampling("cvar:0.05..1") == ("cvar:0.05..1", "auto")
  assert module.split_sampling("cvar:0.05..1~uniform") == ("cvar:0.05..1", "uniform")
  assert module.level_spec("cvar:0.05..1~log", "0.1") == "cvar0.1" and module.is_range("cvar:0.05..1~log")
  # ~ options become run.py flags; they combine, and an unknown one is refused by name
  assert module.split_arm("cvar:0.05..1~log~logfeature") == (
      "cvar:0.05..1", {"level_sampling": "log", "level_feature": "log"})
  assert module.split_arm("cvar0.1") == ("cvar0.1", {})
  assert module.split_sampling("cvar:0.05..1~logfeature") == ("cvar:0.05..1", "auto")
  with pytest.raises(ValueError, match=re.escape("arm 'cvar:0.05..1~lg': unknown option ~lg; allowed: ~log, ")):
    module.split_arm("cvar:0.05..1~lg")


def test_conditioned_levels_against_the_fixed_arms_by_hand():
  module = load_module()
  arm = "cvar:0.05..1~log"
  assert module.fixed_arm(arm, 0.25, {"cvar0.25", "neutral"}) == "cvar0.25"
  assert module.fixed_arm(arm, 1.0, {"cvar0.1", "neutral"}) == "neutral"     # CVaR at level 1 is the mean
  assert module.fixed_arm(arm, 0.5, {"cvar0.1", "neutral"}) is None
  assert module.fixed_arm("wang:-1..0", 0.0, {"neutral"}) is None          # only CVaR's level 1 is the mean
  # Fixed cvar0.1 over 3 seeds: CVaR 250, 250, 250 (no spread: interval [250, 250]); events 1, 1, 1.
  rows = [_row("pm", "d4pg", "cvar0.1", s, 290.0, 250.0, 1.0) for s in range(3)]
  # Neutral over 3 seeds: CVaR 230, 230, 230; events 3, 3, 3.
  rows += [_row("pm", "d4pg", "neutral", s, 295.0, 230.0, 3.0) for s in range(3)]
  # The conditioned actor: at 0.1, CVaR (252 + 254) / 2 = 253 > 250: better; events (1 + 1) / 2 = 1: within.
  rows += [_row("pm", "d4pg", f"{arm}@0.1", s, 291.0, 252.0 + 2 * s, 1.0) for s in range(2)]
  # At 1 (against neutral): CVaR (226 + 228) / 2 = 227 < 230: worse; events 3.5 > 3: worse.
  rows += [_row("pm", "d4pg", f"{arm}@1", s, 296.0, 226.0 + 2 * s, 3.5) for s in range(2)]
  check = {(c["level"], c["metric"]): c for c in module.conditioned_vs_fixed(rows, num_resamples=1000)}
  assert set(check) == {(lv, m) for lv in (0.1, 1.0) for m in module.COMPARED}
  c = check[(0.1, "return_cvar_0.1")]
  assert (c["fixed"], c["fixed_seeds"], c["conditioned_seeds"]) == ("cvar0.1", 3, 2)
  assert (c["fixed_mean"], c["fixed_ci_low"], c["fixed_ci_high"], c["conditioned_mean"]) == (250.0, 250.0, 250.0,
                                                                                              253.0)
  assert (c["verdict"], c["ok"]) == ("better", True)
  assert check[(0.1, "risk_events_per_episode")]["verdict"] == "within"
  assert check[(1.0, "return_cvar_0.1")]["fixed"] == "neutral"
  assert (check[(1.0, "return_cvar_0.1")]["verdict"], check[(1.0, "return_cvar_0.1")]["ok"]) == ("worse", False)
  assert check[(1.0, "risk_events_per_episode")]["verdict"] == "worse"     # 3.5 events > 3: more is worse
  # Fewer events than the fixed arm's interval is better: 0.5 < 1.
  rows[6:8] = [_row("pm", "d4pg", f"{arm}@0.1", s, 291.0, 252.0 + 2 * s, 0.5) for s in range(2)]
  check = {(c["level"], c["metric"]): c for c in module.conditioned_vs_fixed(rows, num_resamples=1000)}
  assert check[(0.1, "risk_events_per_episode")]["verdict"] == "better"
  # The curves: CVaR 253 at 0.1, 227 at 1 (falls with the level: monotone); fixed 250 then 230 (monotone). Events
  # 0.5 then 3.5 (rise: monotone).
  curves = {c["metric"]: c for c in module.level_curves(list(check.values()))}
  assert curves["return_cvar_0.1"]["levels"] == [0.1, 1.0]
  assert curves["return_cvar_0.1"]["conditioned_means"] == [253.0, 227.0]
  assert curves["return_cvar_0.1"]["conditioned_monotone"] and curves["return_cvar_0.1"]["fixed_monotone"]
  assert curves["risk_events_per_episode"]["conditioned_monotone"]
  assert module.is_monotone([0.1, 0.25, 1.0], [260.0, 262.0, 240.0], True) is False   # rises 0.1 -> 0.25
  assert module.is_monotone([1.0, 0.1], [3.0, 1.0], False) is True                    # sorted by level first
  text = module.conditioned_markdown(list(check.values()), list(curves.values()))
  assert "| 250.00 [250.00, 250.00] | 253.00 (2) | better |" in text and "monotone: True" in text
  # Fewer than 3 fixed seeds: no verdict.
  few = [r for r in rows if not (r["risk"] == "cvar0.1" and r["seed"] == 2)]
  c = {(c["level"], c["metric"]): c for c in module.conditioned_vs_fixed(few, num_resamples=100)}
  assert c[(0.1, "return_cvar_0.1")]["verdict"] == "too few seeds" and not c[(0.1, "return_cvar_0.1")]["ok"]


def test_training_cost_is_the_conditioned_time_over_its_seeds_fixed_runs(tmp_path):
  module = load_module()
  # train.csv's episode_seconds summed: 10 + 12.5 = 22.5; without a train.csv, nan.
  (tmp_path / "train.csv").write_text("env_steps,episode_seconds\n1000,10.0\n2000,12.5\n")
  assert module.train_seconds(str(tmp_path)) == 22.5
  assert np.isnan(module.train_seconds(str(tmp_path / "missing")))
  arm = "cvar:0.05..1~log"
  rows = []
  for seed, (fixed_a, fixed_b, cond) in enumerate([(100.0, 120.0, 121.0), (150.0, 250.0, 260.0)]):
    rows += [dict(_row("pm", "d4pg", "neutral", seed, 0, 0, 0), train_seconds=fixed_a),
             dict(_row("pm", "d4pg", "cvar0.1", seed, 0, 0, 0), train_seconds=fixed_b)]
    # one row per evaluated level, all with the run's time
    rows += [dict(_row("pm", "d4pg", f"{arm}@{lv}", seed, 0, 0, 0), train_seconds=cond) for lv in (0.1, 1)]
  # Seed 0: 121 / ((100 + 120) / 2) = 1.1; seed 1: 260 / ((150 + 250) / 2) = 1.3; median (1.1 + 1.3) / 2 = 1.2.
  (cost,) = module.training_cost(rows)
  assert (cost["conditioned"], cost["seeds"]) == (arm, 2)
  assert (cost["median"], cost["low"], cost["high"]) == pytest.approx((1.2, 1.1, 1.3))
  assert "1.20x median (1.10-1.30, 2 seeds)" in module.conditioned_markdown([], [], [cost])
  # A fixed run without a train.csv (nan) is left out: seed 1's ratio becomes 260 / 250 = 1.04 (its cvar0.1 alone).
  rows[4]["train_seconds"] = float("nan")
  assert (module.training_cost(rows)[0]["low"], module.training_cost(rows)[0]["high"]) == pytest.approx((1.04, 1.1))
  rows[5]["train_seconds"] = float("nan")   # no fixed time at all for seed 1: only seed 0 counts
  assert (module.training_cost(rows)[0]["seeds"], module.training_cost(rows)[0]["median"]) == (1, pytest.approx(1.1))


def test_split_level():
  module = load_module()
  assert module.split_level("cvar:0.05..1~log@0.25") == ("cvar:0.05..1~log", 0.25)
  assert module.split_level("cvar0.1") == ("cvar0.1", None)


def test_late_rows_average_the_evaluations_in_the_window_by_hand(tmp_path):
  stats = load_module()
  run = tmp_path / "run"
  run.mkdir()
  columns = "env_steps,learner_steps,episodes,return_mean,return_std,return_min,return_cvar_0.1,risk_events_mean"
  rows = ["0,0,10,1.0,0,0,0.0,0.0", "25,25,10,2.0,0,0,1.0,4.0", "50,50,10,3.0,0,0,2.0,3.0",
          "75,75,10,5.0,0,0,4.0,1.0", "100,100,10,7.0,0,0,3.0,2.0"]
  (run / "eval.csv").write_text("\n".join([columns] + rows) + "\n")
  # start 0.5 of the last frame 100: the evaluations at 50, 75, 100. Means: return (3 + 5 + 7) / 3 = 5,
  # CVaR-0.1 (2 + 4 + 3) / 3 = 3, events (3 + 1 + 2) / 3 = 2.
  (row,) = stats.late_rows("t", "d4pg", "cvar0.1", 3, str(run), 0.5)
  assert (row["from_frames"], row["to_frames"], row["evaluations"]) == (50, 100, 3)
  assert (row["return_mean"], row["return_cvar_0.1"], row["risk_events_per_episode"]) == (5.0, 3.0, 2.0)
  assert row["seed"] == 3 and row["risk"] == "cvar0.1"
  # 0.76: only 100 (75 < 76); 0: all five ((0 + 4 + 3 + 1 + 2) / 5 = 2 events).
  assert stats.late_rows("t", "d4pg", "cvar0.1", 3, str(run), 0.76)[0]["evaluations"] == 1
  assert stats.late_rows("t", "d4pg", "cvar0.1", 3, str(run), 0.0)[0]["risk_events_per_episode"] == 2.0
  # A range's training evaluations draw levels: no late row; nor without eval.csv.
  assert stats.late_rows("t", "d4pg", "cvar:0.05..1", 3, str(run), 0.5) == []
  assert stats.late_rows("t", "d4pg", "cvar0.1", 3, str(tmp_path / "none"), 0.5) == []
  # A task without risky events (no risk_events_mean column): nan events, the rest as before.
  (run / "eval.csv").write_text("\n".join([columns.rsplit(",", 1)[0]] + [r.rsplit(",", 1)[0] for r in rows]) + "\n")
  (plain,) = stats.late_rows("t", "d4pg", "cvar0.1", 3, str(run), 0.5)
  assert plain["return_mean"] == 5.0 and np.isnan(plain["risk_events_per_episode"])
  with pytest.raises(ValueError, match=r"late window's start 1.5 must lie in \[0, 1\]"):
    stats.late_rows("t", "d4pg", "cvar0.1", 3, str(run), 1.5)
  # The late rows pair by seed like the final ones: cvar0.1 minus neutral, one seed, (d, d, d).
  neutral = dict(row, risk="neutral", risk_events_per_episode=3.5)
  (events,) = [c for c in stats.compare([neutral, row]) if c["metric"] == "risk_events_per_episode"]
  assert (events["difference"], events["ci_low"], events["ci_high"]) == (-1.5, -1.5, -1.5)


def test_collecting_archived_runs_writes_the_final_and_the_late_comparison(tmp_path):
  """risk_tradeoff.py --train=false on three archived seeds of the cliff (D4PG, neutral and cvar0.1, 50k frames):
  nothing trains or evaluates (the reports are there and fresh); comparison.md and late.md are written, late.csv's
  rows equal tradeoff_stats' from the same folders; SDPG, asked for but not run, gets no rows."""
  import os
  import shutil
  import subprocess
  import sys
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  archive = os.path.join(root, "benchmarks", "results", "risk_tradeoff_cliff_wang", "runs")
  runs, out = tmp_path / "runs", tmp_path / "out"
  arms = [(r, s) for r in ("neutral", "cvar0.1") for s in range(3)]
  names = [f"point_mass_cliff_d4pg_{r}_seed{s}" for r, s in arms]
  for name in names:
    shutil.copytree(os.path.join(archive, name), runs / name)   # copy2: mtimes kept, so the reports stay fresh
  def collect(*extra):
    return subprocess.run(
        [sys.executable, os.path.join(root, "benchmarks", "risk_tradeoff.py"), "--tasks=point_mass_cliff",
         "--agents=d4pg", "--risks=neutral,cvar0.1", "--seeds=0,1,2", "--num_steps=50000", f"--runs={runs}",
         f"--out={out}", "--train=false", "--bootstrap=200", *extra], capture_output=True, text=True, timeout=300,
        env={**os.environ, "MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"})
  refused = collect("--late_from=1.5")
  assert refused.returncode != 0 and "--late_from=1.5: must lie in [0, 1]" in refused.stderr, refused.stderr[-2000:]
  assert not out.exists()
  result = collect("--agents=d4pg,sdpg")   # an agent with no runs: its panels say so, it gets no rows
  assert result.returncode == 0, result.stderr[-3000:]
  assert "| sdpg |" not in (out / "comparison.md").read_text()
  assert "launch/run.py" not in result.stdout and "launch/evaluate.py" not in result.stdout
  for name in names:   # each finished run archived (its small files; no checkpoints)
    assert (out / "runs" / name / "evaluation" / "report.json").exists()
    assert not (out / "runs" / name / "checkpoints").exists()
  stats = load_module()
  late = stats.read_csv(out / "late.csv")
  expected = stats.compare([row for (r, s), name in zip(arms, names) for row in stats.late_rows(
      "point_mass_cliff", "d4pg", r, s, str(runs / name), 0.6)], num_resamples=200)
  assert len(expected) == 3
  assert [(r["metric"], float(r["difference"])) for r in late] == [(e["metric"], e["difference"]) for e in expected]
  assert "30000-50000 (3 evaluations)" in (out / "late.md").read_text()
  # the runs' 50k frames (eval_report.json's env_steps) in the frames column
  assert "| point_mass_cliff | d4pg | 50000 | cvar0.1 | risk_events_per_episode | 3 |" in (
      out / "comparison.md").read_text()


def test_config_changes_name_what_differs_from_the_recipe_and_keep_configs_apart(tmp_path):
  """A run's settings against its agent's recipe: only the changed fields, sorted, in --config's syntax; compare()
  never pairs a neutral arm of one config with a risk-averse arm of another."""
  import dataclasses
  import json
  import agents
  stats = load_module()
  recipe = dataclasses.asdict(agents.PRESETS["sdpg"]["control"])
  def run(name, **changes):
    folder = tmp_path / name
    folder.mkdir()
    saved = {k: list(v) if isinstance(v, tuple) else v for k, v in {**recipe, **changes}.items()}
    (folder / "config.json").write_text(json.dumps({"format": 2, "agent": "sdpg", "agent_config": saved}))
    return str(folder)
  assert stats.config_changes(run("recipe")) == ""
  assert stats.config_changes(str(tmp_path / "missing")) == ""
  changed = run("changed", n_step=recipe["n_step"] + 7, noise_mode="add" if recipe["noise_mode"] != "add" else "concat",
                critic_hidden_sizes=(64, 64))
  expected = (f"critic_hidden_sizes=(64,64),n_step={recipe['n_step'] + 7},"
              f"noise_mode={'add' if recipe['noise_mode'] != 'add' else 'concat'}")
  assert stats.config_changes(changed) == expected
  assert stats.agent_label({"agent": "sdpg", "config": "n_step=10"}) == "sdpg (n_step=10)"
  assert stats.agent_label({"agent": "d4pg", "config": ""}) == "d4pg"
  # Two configs on one task: each risk-averse arm is paired with its own config's neutral arm only. Config "a":
  # cvar0.1 minus neutral = 5 - 0 = +5 on seeds 0-2; config "b" has no neutral arm, so no row.
  rows = [dict(_row("pm", "sdpg", "neutral", s, 0.0, 0.0, 1.0), config="a") for s in range(3)]
  rows += [dict(_row("pm", "sdpg", "cvar0.1", s, 5.0, 5.0, 0.0), config="a") for s in range(3)]
  rows += [dict(_row("pm", "sdpg", "cvar0.1", s, 50.0, 50.0, 0.0), config="b") for s in range(3)]
  table = stats.compare(rows, num_resamples=200)
  assert {(c["config"], c["metric"], c["difference"]) for c in table} == {
      ("a", "return_mean", 5.0), ("a", "return_cvar_0.1", 5.0), ("a", "risk_events_per_episode", -1.0)}
  assert "| pm | sdpg (a) |  | cvar0.1 | return_mean | 3 |" in stats.comparison_markdown(table)   # no frames given


def test_compare_pairs_only_runs_of_one_training_budget():
  """One task and agent trained to two budgets (D4PG's graded arms at 200k frames, SDPG's at 300k, or a run continued
  further): each risk-averse arm is paired with the neutral arm of its own budget, and the row names its frames."""
  stats = load_module()
  rows = [dict(_row("pm", "sdpg", "neutral", s, 100.0, 0.0, 2.0), env_steps=200000) for s in range(3)]
  rows += [dict(_row("pm", "sdpg", "cvar0.1", s, 90.0, 30.0, 1.0), env_steps=200000) for s in range(3)]
  rows += [dict(_row("pm", "sdpg", "neutral", s, 120.0, 10.0, 1.5), env_steps=300000) for s in range(3)]
  rows += [dict(_row("pm", "sdpg", "cvar0.1", s, 125.0, 60.0, 0.5), env_steps=300000) for s in range(3)]
  table = stats.compare(rows, num_resamples=200)
  # 200k: 90 - 100 = -10, 30 - 0 = +30, 1 - 2 = -1; 300k: 125 - 120 = +5, 60 - 10 = +50, 0.5 - 1.5 = -1.
  assert {(c["frames"], c["metric"], c["difference"]) for c in table} == {
      (200000, "return_mean", -10.0), (200000, "return_cvar_0.1", 30.0), (200000, "risk_events_per_episode", -1.0),
      (300000, "return_mean", 5.0), (300000, "return_cvar_0.1", 50.0), (300000, "risk_events_per_episode", -1.0)}
  assert "| pm | sdpg | 300000 | cvar0.1 | return_cvar_0.1 | 3 | 10.00 | 60.00 | +50.00 * |" in (
      stats.comparison_markdown(table))
  # a 300k cvar0.1 arm with no 300k neutral arm is not paired with the 200k one
  unmatched = [r for r in rows if (r["risk"], r["env_steps"]) in {("neutral", 200000), ("cvar0.1", 300000)}]
  assert not stats.compare(unmatched, num_resamples=50)
