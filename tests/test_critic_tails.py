"""benchmarks/critic_tail_stats.py (behind critic_tails.py and critic_tail_by_speed.py): start-state CVaR-0.1 against
Monte-Carlo, the critic's tail by speed and the generator's bend, by hand."""
import json
import os

import numpy as np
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


def test_tail_by_bin_by_hand():
  # speeds 1, 2.5, 3, 5 in bins [0, 2), [2, 4), [4, 6): the first holds state 0, the second states 1-2, the third 3.
  rows = tails.tail_by_bin(np.array([1.0, 2.5, 3.0, 5.0]), np.array([10.0, 20.0, 22.0, 30.0]),
                           np.array([9.0, 15.0, 19.0, -10.0]), [0.0, 2.0, 4.0, 6.0, 8.0])
  assert [(r["low"], r["states"]) for r in rows] == [(0.0, 1), (2.0, 2), (4.0, 1)]  # the empty [6, 8) is left out
  # [2, 4): mean (20 + 22) / 2 = 21, risk (15 + 19) / 2 = 17, gap 4; [4, 6): 30 - (-10) = 40.
  assert rows[1]["mean"] == pytest.approx(21.0) and rows[1]["risk"] == pytest.approx(17.0)
  assert rows[1]["gap"] == pytest.approx(4.0) and rows[2]["gap"] == pytest.approx(40.0)


def test_visited_with_speed_records_every_agent_step():
  from sdpg_control import envs
  env = envs.make_environment("cheetah_run", seed=0)
  calls = []
  policy = lambda params, key, o: (calls.append(o), np.zeros(6, np.float32))[1]   # a limp cheetah
  o, a, speed = tails.visited_with_speed(env, policy, None, episodes=1, repeat=2)
  # 1000 frames at action repeat 2: 500 agent steps, one observation, action and speed each.
  assert o.shape[0] == a.shape[0] == speed.shape[0] == len(calls) == 500
  assert np.all(a == 0) and np.all(np.abs(speed) < 1.0)   # unpowered, it barely moves


def test_affine_share_by_hand():
  # z = 2 q + 5 is an affine map of the noise: R^2 = 1.
  q = np.array([[-1.0], [0.0], [1.0]])
  assert tails.affine_share(q, 2.0 * q[:, 0] + 5.0) == pytest.approx(1.0)
  # z = (0, 0, 3): mean 1; slope cov(q, z) / var(q) = ((-1)(-1) + 0 + (1)(2)) / 3 / (2 / 3) = 1.5; the fit
  # 1 + 1.5 q = (-0.5, 1, 2.5) leaves (0.5, -1, 0.5), variance 1.5 / 3 = 0.5, against var(z) = (1 + 1 + 4) / 3 = 2:
  # R^2 = 1 - 0.5 / 2 = 0.75.
  assert tails.affine_share(q, np.array([0.0, 0.0, 3.0])) == pytest.approx(0.75)
  assert tails.affine_share(q, np.zeros(3)) == 1.0   # a point mass: nothing left to bend


def test_noise_grid_scalar_is_the_normal_quantiles():
  # Levels 4: midpoints 1/8, 3/8, 5/8, 7/8; Phi^-1(7/8) = 1.1503, Phi^-1(5/8) = 0.3186 (normal table).
  q = tails.noise_grid(4, 1)
  assert q.shape == (4, 1)
  np.testing.assert_allclose(q[:, 0], [-1.1503, -0.3186, 0.3186, 1.1503], atol=1e-4)
  assert tails.noise_grid(5, 3).shape == (5, 3)


def test_generator_rows_by_hand():
  # Two generators on a 4-level grid q = -1.5, -0.5, 0.5, 1.5: generator 0 affine (z = 2 q + 10: 7, 9, 11, 13),
  # generator 1 bent (0, 10, 10, 10). alpha 0.25: the lowest round(0.25 * 4) = 1 sample.
  q = np.array([[-1.5], [-0.5], [0.5], [1.5]])
  z = np.array([7.0, 9.0, 11.0, 13.0, 10.0, 0.0, 10.0, 10.0])   # generator 1's samples unsorted
  g0, g1 = tails.generator_rows(3, q, z, num_critics=2, alpha=0.25)
  assert (g0["step"], g0["generator"], g1["generator"]) == (3, 0, 1)
  assert g0["affine_share"] == pytest.approx(1.0) and g0["mean"] == 10.0 and g0["cvar"] == 7.0
  # std of (7, 9, 11, 13): sqrt((9 + 1 + 1 + 9) / 4) = sqrt(5).
  assert g0["std"] == pytest.approx(np.sqrt(5.0))
  # Generator 1 in noise order (10, 0, 10, 10): mean 7.5; slope cov / var = (-1.5 (2.5) - 0.5 (-7.5) + 0.5 (2.5)
  # + 1.5 (2.5)) / 4 / 1.25 = 5 / 4 / 1.25 = 1; the fit 7.5 + q = (6, 7, 8, 9) leaves (4, -7, 2, 1), variance
  # (16 + 49 + 4 + 1) / 4 = 17.5, against var(z) = (6.25 + 56.25 + 6.25 + 6.25) / 4 = 18.75: R^2 = 1 - 17.5 / 18.75.
  assert g1["affine_share"] == pytest.approx(1.0 - 17.5 / 18.75)
  assert g1["cvar"] == 0.0 and g1["q_0.5"] == 10.0


def test_visited_without_a_reading():
  from sdpg_control import envs
  env = envs.make_environment("point_mass_cliff_steep", seed=0)
  o, a, readings = tails.visited(env, lambda params, key, o: np.zeros(2, np.float32), None, episodes=1, repeat=1)
  assert readings is None and o.shape[0] == a.shape[0] > 0
