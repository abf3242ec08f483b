"""benchmarks/critic_tail_stats.py (behind critic_tails.py): start-state CVaR-0.1 against Monte-Carlo, by hand."""
import json
import os

import pytest

import benchmark_modules

tails = benchmark_modules.load("critic_tail_stats.py", "critic_tail_stats")


def _run(tmp_path, name, critic, agent="d4pg", risk="cvar0.1"):
  os.makedirs(tmp_path / name / "evaluation")
  with open(tmp_path / name / "evaluation" / "report.json", "w") as f:
    json.dump({"agent": agent, "risk": risk, "critic": critic}, f)
  return str(tmp_path / name)


def test_errors_by_hand_with_and_without_the_pooled_view(tmp_path):
  pooled = _run(tmp_path, "a", {"predicted_mean": 96.0, "monte_carlo_bootstrapped_mean": 90.5, "atoms": 101,
                                "predicted_cvar0.1": 83.0, "predicted_pooled_cvar0.1": 82.0,
                                "monte_carlo_bootstrapped_cvar0.1": 80.5})
  old = _run(tmp_path, "b", {"predicted_mean": 88.0, "monte_carlo_bootstrapped_mean": 90.0, "atoms": 51,
                             "predicted_cvar0.1": 64.0, "monte_carlo_bootstrapped_cvar0.1": 82.25})
  a, b = tails.tail_row(pooled), tails.tail_row(old)
  # pooled: 82.0 - 80.5 = +1.5 (the pooled view, not the per-state 83.0); mean 96.0 - 90.5 = +5.5
  assert a["pooled"] and a["cvar_error"] == pytest.approx(1.5) and a["mean_error"] == pytest.approx(5.5)
  # no pooled view: the per-state mean 64.0 - 82.25 = -18.25, marked as a bound; mean 88.0 - 90.0 = -2.0
  assert not b["pooled"] and b["cvar_error"] == pytest.approx(-18.25) and b["mean_error"] == pytest.approx(-2.0)
  table = tails.markdown([a, b])
  assert "| a | 101 atoms | 96.00 | 90.50 | 82.00 | 80.50 | +1.50 | +5.50 |" in table
  assert "| b | 51 atoms | 88.00 | 90.00 | <= 64.00 | 82.25 | <= -18.25 | -2.00 |" in table
  # one group per support; gaps: a 96.0 - 82.0 = 14.0 against 90.5 - 80.5 = 10.0; b 88.0 - 64.0 = 24.0 against 7.75
  assert "| d4pg | 101 atoms | 1 | +1.50..+1.50 (+1.50) | 14.00-14.00 | 10.00-10.00 |" in table
  assert "| d4pg | 51 atoms | 1 | -18.25..-18.25 (-18.25) | 24.00-24.00 | 7.75-7.75 |" in table


def test_bad_folders_are_named(tmp_path):
  os.makedirs(tmp_path / "empty")
  with pytest.raises(ValueError, match="empty.*not an evaluation report"):
    tails.tail_row(str(tmp_path / "empty"))
  broken = _run(tmp_path, "broken", {"predicted_mean": 1.0})   # no CVaR-0.1 fields
  with pytest.raises(ValueError, match="broken.*KeyError"):
    tails.tail_row(broken)
  with pytest.raises(ValueError, match="nothing_here"):
    tails.expand([str(tmp_path / "nothing_here*")])
  assert tails.expand([str(tmp_path / "b*"), str(tmp_path / "broken")]) == [str(tmp_path / "broken")]
