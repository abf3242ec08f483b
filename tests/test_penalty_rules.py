"""The speed-penalty rule on recorded trajectories (benchmarks/penalty_rules.py) and reading a run folder back
(agents/runs.py)."""
import json
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
import penalty_rules  # noqa: E402
from agents import runs  # noqa: E402


class _AllHit:
  """An rng whose every uniform draw is 0, so every fast step is penalised (p > 0)."""

  def random(self, shape):
    return np.zeros(shape)


def test_penalised_returns_by_hand():
  # Two episodes of 3 steps; v_max = 2, so the steps at 3 and 2.5 m/s are fast, 2.0 is not (strictly above).
  speed = np.array([[3.0, 1.0, 2.5], [2.0, 2.0, 2.0]])
  reward = np.array([[0.3, 0.1, 0.25], [0.2, 0.2, 0.2]])
  rule = penalty_rules.Rule(2.0, 0.5, -10.0)
  episode, discounted, hits = penalty_rules.penalised_returns(speed, reward, rule, 0.5, _AllHit(), draws=2)
  # Episode 0, both fast steps hit: -10 + 0.1 - 10 = -19.9; discounted -10 + 0.5 * 0.1 + 0.25 * -10 = -12.45.
  # Episode 1, never fast: 0.6; discounted 0.2 + 0.1 + 0.05 = 0.35. Each episode appears draws = 2 times.
  np.testing.assert_allclose(episode, [-19.9, -19.9, 0.6, 0.6])
  np.testing.assert_allclose(discounted, [-12.45, -12.45, 0.35, 0.35])
  np.testing.assert_array_equal(hits, [2, 2, 0, 0])


def test_penalised_returns_rate():
  # 4000 draws of one episode with 100 fast steps at p = 0.1: 10 penalties per episode on average.
  rng = np.random.default_rng(0)
  _, _, hits = penalty_rules.penalised_returns(np.full((1, 100), 5.0), np.ones((1, 100)),
                                               penalty_rules.Rule(2.0, 0.1, -1.0), 1.0, rng, draws=4000)
  assert abs(hits.mean() - 10.0) < 0.2


@pytest.mark.parametrize("text, message", [("2:0.05", "not v_max:p:c"), ("a:0.1:-5", "not v_max:p:c"),
                                           ("2:1.5:-5", "not a probability"), ("2..4..6:0.1:-5", "not v_max:p:c"),
                                           ("2..x:0.1:-5", "not v_max:p:c"), ("3..2:0.1:-5", "must be above")])
def test_parse_rule_refusals(text, message):
  with pytest.raises(ValueError, match=message):
    penalty_rules.parse_rule(text)
  assert str(penalty_rules.parse_rule("2:0.05:-5")) == "2:0.05:-5"
  assert penalty_rules.parse_rule("2..6:0.01:-60") == penalty_rules.Rule(2.0, 0.01, -60.0, 6.0)
  assert str(penalty_rules.parse_rule("2..6:0.01:-60")) == "2..6:0.01:-60"


def test_graded_rule_probability_and_returns_by_hand():
  # 2..6:0.4:-10: p = 0.4 clip((v - 2) / 4, 0, 1)^2. At 1 and 2 m/s: 0; at 3: 0.4 / 16 = 0.025; at 4: 0.4 / 4 = 0.1;
  # at 6 and 8: 0.4 (capped).
  rule = penalty_rules.Rule(2.0, 0.4, -10.0, 6.0)
  np.testing.assert_allclose(rule.probability(np.array([1.0, 2.0, 3.0, 4.0, 6.0, 8.0])),
                             [0.0, 0.0, 0.025, 0.1, 0.4, 0.4])
  # An rng drawing 0.05 everywhere hits where p > 0.05: the steps at 4 and 7 m/s, not 3 (0.025) nor 1.5 (0).
  class Draws:
    def random(self, shape):
      return np.full(shape, 0.05)
  speed, reward = np.array([[4.0, 3.0, 1.5, 7.0]]), np.array([[0.4, 0.3, 0.15, 0.7]])
  episode, discounted, hits = penalty_rules.penalised_returns(speed, reward, rule, 0.5, Draws())
  # Rewards (-10, 0.3, 0.15, -10): sum -19.55; discounted -10 + 0.15 + 0.0375 - 1.25 = -11.0625.
  np.testing.assert_allclose(episode, [-19.55])
  np.testing.assert_allclose(discounted, [-11.0625])
  np.testing.assert_array_equal(hits, [2])


def test_run_folder_errors(tmp_path):
  with pytest.raises(runs.RunFolderError, match="no config.json"):
    runs.read(str(tmp_path))
  (tmp_path / "config.json").write_text(json.dumps({"format": 2, "agent": "ppo", "experiment": {}, "agent_config": {}}))
  with pytest.raises(runs.RunFolderError, match="unknown agent 'ppo'; allowed: sdpg, d4pg"):
    runs.read(str(tmp_path))


def test_cheetah_rule_is_the_one_the_committed_traces_support():
  """cheetah_run_risky's rule is the first of benchmarks/results/speed_penalty_traces.json, and on that learned
  runner's trajectories it offers the trade-off: full throttle has the higher mean but a lower CVaR-0.1 than some
  slower throttle."""
  from sdpg_control.envs import risky
  root = os.path.join(os.path.dirname(__file__), "..")
  with open(os.path.join(root, "benchmarks", "results", "speed_penalty_traces.json")) as f:
    traces = json.load(f)
  task = risky.RiskyCheetah()
  rule = str(penalty_rules.Rule(task.v_max, task.prob, task.penalty))
  assert traces["rows"][0]["rule"] == rule == "3:0.004:-40"
  rows = {row["throttle"]: row for row in traces["rows"] if row["rule"] == rule}
  full = rows.pop(1.0)
  assert any(row["return_mean"] < full["return_mean"] and row["return_cvar_0.1"] > full["return_cvar_0.1"]
             for row in rows.values())


def test_graded_cheetah_rule_is_the_one_the_committed_traces_support():
  """cheetah_run_graded's rule is among benchmarks/results/speed_penalty_graded.json's, and on that learned runner's
  throttled trajectories both objectives have an interior optimum: the mean's best throttle is neither full throttle
  nor the tail's best, and a slower throttle has the higher CVaR-0.1."""
  from sdpg_control import envs
  from sdpg_control.envs import risky
  root = os.path.join(os.path.dirname(__file__), "..")
  with open(os.path.join(root, "benchmarks", "results", "speed_penalty_graded.json")) as f:
    traces = json.load(f)
  recorded = risky.penalty_rule(envs.make_environment("cheetah_run_graded", seed=0))
  assert recorded == {"prob": 0.004, "penalty": -80.0, "v_max": 2.5, "v_full": 5.0}
  rule = str(penalty_rules.Rule(recorded["v_max"], recorded["prob"], recorded["penalty"], recorded["v_full"]))
  assert rule == "2.5..5:0.004:-80"
  rows = [row for row in traces["rows"] if row["rule"] == rule]
  assert len(rows) >= 3
  best_mean = max(rows, key=lambda row: row["return_mean"])
  best_tail = max(rows, key=lambda row: row["return_cvar_0.1"])
  assert best_mean["throttle"] < 1.0 and best_tail["throttle"] < best_mean["throttle"]
  full = next(row for row in rows if row["throttle"] == 1.0)
  assert full["return_mean"] < best_mean["return_mean"] and full["return_cvar_0.1"] < best_mean["return_cvar_0.1"]


def test_masked_penalised_returns_by_hand():
  # One episode of 4 steps, risky at steps 1 and 3 (the point mass in its band), every draw a hit (p > 0):
  # rewards (.5, .6, .7, .8) -> (.5, -100, .7, -100): sum -198.8; discounted at .5: .5 - 50 + .175 - 12.5 = -61.825
  episode, discounted, hits = penalty_rules.masked_penalised_returns(
      np.array([[False, True, False, True]]), np.array([[0.5, 0.6, 0.7, 0.8]]), 0.01, -100.0, 0.5, _AllHit())
  np.testing.assert_allclose(episode, [-198.8])
  np.testing.assert_allclose(discounted, [-61.825])
  np.testing.assert_array_equal(hits, [2])
  with pytest.raises(ValueError, match="risky"):
    penalty_rules.masked_penalised_returns(np.zeros((2, 3), bool), np.zeros((2, 4)), 0.1, -1.0, 1.0, _AllHit())


def test_scripted_point_mass_rules(tmp_path):
  """risky_tasks_scripted.py --rules: with p = 1 every band step is a penalty, so the events per episode equal the
  band steps; the way around never enters the band; a malformed rule exits with its text named."""
  import json
  import subprocess
  import sys
  root = os.path.join(os.path.dirname(__file__), "..")
  script = os.path.join(root, "benchmarks", "risky_tasks_scripted.py")
  out = tmp_path / "rules.json"
  env = {**os.environ, "MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"}
  subprocess.run([sys.executable, script, "--rules=1:-5,0:-5", "--episodes=2", "--draws=2", f"--out={out}"],
                 check=True, capture_output=True, cwd=root, env=env)
  table = json.load(open(out))["rules"]
  for policy in ("straight", "diagonal"):
    row = table["1:-5"][policy]
    assert row["band_steps_per_episode"] > 10
    assert row["risk_events_per_episode"] == row["band_steps_per_episode"]
    assert table["0:-5"][policy]["risk_events_per_episode"] == 0.0
    assert table["0:-5"][policy]["return_mean"] > row["return_mean"]
  assert table["1:-5"]["around"]["band_steps_per_episode"] == 0.0
  bad = subprocess.run([sys.executable, script, "--rules=0.01"], capture_output=True, text=True, cwd=root, env=env)
  assert bad.returncode != 0 and "'0.01' is not p:c" in bad.stderr


def test_scripted_point_mass_live_table_names_the_task_rule(tmp_path):
  """risky_tasks_scripted.py without --rules plays the task itself: its JSON and .md carry the task's own rule, and
  the way around the band meets no penalty."""
  import json
  import subprocess
  import sys
  from sdpg_control import envs
  root = os.path.join(os.path.dirname(__file__), "..")
  out = tmp_path / "live.json"
  env = {**os.environ, "MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"}
  subprocess.run([sys.executable, os.path.join(root, "benchmarks", "risky_tasks_scripted.py"), "--episodes=2",
                  f"--out={out}"], check=True, capture_output=True, cwd=root, env=env)
  task = envs.make_environment("point_mass_risky", seed=0).task
  result = json.load(open(out))
  assert result["rule"] == {"prob": task.prob, "penalty": task.penalty}
  assert result["policies"]["around"]["risk_events_per_episode"] == 0.0
  table = (tmp_path / "live.md").read_text()
  assert f"replaced by {task.penalty:g} with p = {task.prob:g}" in table
  assert all(f"| {name} |" in table for name in ("straight", "diagonal", "around"))
