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
                                           ("2:1.5:-5", "not a probability")])
def test_parse_rule_refusals(text, message):
  with pytest.raises(ValueError, match=message):
    penalty_rules.parse_rule(text)
  assert str(penalty_rules.parse_rule("2:0.05:-5")) == "2:0.05:-5"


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
