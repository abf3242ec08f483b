"""benchmarks/risky_path_stats.py (risky_paths.py's numbers): one episode's path through or around the band, by hand."""
import numpy as np

import benchmark_modules  # noqa: E402  (pytest puts tests/ on sys.path: no __init__.py there)


def load_module():
  return benchmark_modules.load("risky_path_stats.py", "risky_path_stats")


def test_a_path_through_the_band_and_one_around_it():
  module = load_module()
  # Straight along y = 0.1 from x = -0.1 to 0.3 in steps of 0.1: x = -0.1, 0, 0.1, 0.2, 0.3. Only x = 0 is in the band
  # (|x| <= 0.05, |y| <= 0.24), and its reward is the penalty -20; the others earn 1.
  through = np.array([[-0.1, 0.1], [0.0, 0.1], [0.1, 0.1], [0.2, 0.1], [0.3, 0.1]])
  rewards = np.array([1.0, -20.0, 1.0, 1.0, 1.0])
  band = np.array([False, True, False, False, False])
  stats = module.path_stats(through, rewards, band, penalty=-20.0, goal_x=0.25, band_half_height=0.24)
  # return 4 * 1 - 20 = -16; crossing at step 1 (x = 0) with |y| = 0.1 (inside 0.24: not around); the one band step
  # was reached by a move of 0.1; x >= 0.25 first at step 4, so 5 steps
  assert stats == {"return": -16.0, "penalties": 1, "band_steps": 1, "entered_band": True, "crossing_abs_y": 0.1,
                   "went_around": False, "band_speed": 0.1, "steps_to_goal": 5}
  # The same x at y = 0.27 (the gap by the wall): no band step, no speed in it, crossed around
  around = through + np.array([0.0, 0.17])
  stats_around = module.path_stats(around, np.ones(5), np.zeros(5, bool), -20.0, 0.25, 0.24)
  assert stats_around["went_around"] and not stats_around["entered_band"] and np.isnan(stats_around["band_speed"])
  assert np.isclose(stats_around["crossing_abs_y"], 0.27) and stats_around["return"] == 5.0
  row = module.summarise([stats, stats_around])
  # means of the two: return (-16 + 5) / 2 = -5.5; CVaR-0.1 of two returns is the lower one, -16; band speed ignores
  # the episode without band steps: 0.1
  assert row["return_mean"] == -5.5 and row["return_cvar_0.1"] == -16.0 and np.isclose(row["band_speed"], 0.1)
  assert row["went_around_share"] == 0.5 and row["penalties_per_episode"] == 0.5
  assert "| a | -5.5 | -16.0 | 0.50 |" in module.markdown([{"run": "a", **row}])


def test_where_a_cliff_episode_holds_by_hand():
  module = load_module()
  # Six control steps: x = 0, 0.1, 0.2 | 0.2, 0.24, 0.22; the second half (steps 3-5) holds at mean x 0.22 with std
  # sqrt(((0.02)^2 + (0.02)^2 + 0) / 3) = 0.01633. Beyond x = 0.10 (the hazard): steps 2-5, 4 steps; step 4 slipped
  # (-15), the others earn 0.5 each: return 5 * 0.5 - 15 = -12.5.
  positions = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.2, 0.0], [0.24, 0.0], [0.22, 0.0]])
  rewards = np.array([0.5, 0.5, 0.5, 0.5, -15.0, 0.5])
  hazard = positions[:, 0] > 0.10 + 1e-9   # x = 0.1 itself is not beyond 0.10
  stats = module.hold_stats(positions, rewards, hazard, penalty=-15.0)
  assert stats["slips"] == 1 and stats["hazard_steps"] == 4 and stats["return"] == -12.5
  assert np.isclose(stats["hold_x"], 0.22) and np.isclose(stats["hold_x_std"], 0.016330, atol=1e-6)
  calm = module.hold_stats(positions, np.full(6, 0.5), hazard, penalty=-15.0)   # no slip: return 3
  row = module.summarise_holds([stats, calm])
  # means of the two: return (-12.5 + 3) / 2 = -4.75, slips 0.5; CVaR-0.1 of two returns is the lower, -12.5
  assert np.isclose(row["return_mean"], -4.75) and row["slips_per_episode"] == 0.5
  assert np.isclose(row["return_cvar_0.1"], -12.5) and np.isclose(row["hold_x"], 0.22)
  assert "| hold x (2nd half) |" in module.holds_markdown([{"run": "r", **row}])


def test_action_slopes_by_hand():
  module = load_module()
  import risk
  from sdpg_control.experiments.builder import ReturnDistribution

  # A critic whose samples are 2 a_x + (-1, 0, 1) (mean slope 2, every quantile's slope 2) and whose categorical
  # twin puts p(1) = 0.5 + 0.25 a_x on atoms (0, 1): its mean is p(1), slope 0.25.
  samples = lambda o, a: ReturnDistribution(samples=2.0 * a[:, :1] + np.array([[-1.0, 0.0, 1.0]]))
  probs = lambda o, a: ReturnDistribution(probs=np.stack([0.5 - 0.25 * a[:, 0], 0.5 + 0.25 * a[:, 0]], -1),
                                          atoms=np.array([0.0, 1.0]))
  o = np.zeros((2, 3), np.float32)
  # The second state's x action is at the bound 1: up is clipped to 1, down is 0.95, and the difference is divided
  # by the 0.05 actually taken, so its slope is still 2 (not 1, as a division by 2h would give).
  a = np.array([[0.0, 0.3], [1.0, -0.2]], np.float32)
  measures = {"mean": risk.parse("neutral"), "cvar": risk.parse("cvar0.5")}
  slopes = module.action_slopes(samples, o, a, measures)
  assert np.isclose(slopes["mean"], 2.0, atol=1e-4) and np.isclose(slopes["cvar"], 2.0, atol=1e-4)
  assert np.isclose(module.action_slopes(probs, o, a, {"mean": measures["mean"]})["mean"], 0.25, atol=1e-5)
  # the y component (index 1) moves nothing here
  assert np.isclose(module.action_slopes(samples, o, a, measures, component=1)["mean"], 0.0, atol=1e-6)
  row = {"run": "r", **module.summarise_holds([{"return": 1.0, "slips": 0, "hazard_steps": 0, "hold_x": 0.2,
                                                  "hold_x_std": 0.0}]),
         "action_x_own": 0.5, "slope_measure_own": -0.25, "slope_mean_own": 0.0}
  table = module.holds_markdown([row, {"run": "s", **{k: v for k, v in row.items() if k != "slope_mean_own"}}])
  assert "| 0.500 | -0.25 | 0.00 |" in table and "| 0.500 | -0.25 | - |" in table


def test_tail_gap_profile_by_hand():
  module = load_module()
  from sdpg_control.experiments.builder import ReturnDistribution

  # Samples a_x * (-10, 0, 0, 0, 0, 0, 0, 0, 0, +10) at each state: mean 0; CVaR-0.1 of 10 samples is the lowest
  # one, -10 |a_x|, so the gap mean - CVaR is 10 |a_x|. Actions x 0.2 and 0.4; offsets -0.2, 0, +0.8 move them to
  # (0, 0.2), (0.2, 0.4), (1.0 clipped from 1.0, 1.0 clipped from 1.2): gaps 10 (0 + 0.2) / 2 = 1, 10 (0.2 + 0.4) / 2
  # = 3, 10 (1 + 1) / 2 = 10.
  spread = np.array([[-10.0] + [0.0] * 8 + [10.0]])
  at = lambda o, a: ReturnDistribution(samples=np.abs(a[:, :1]) * spread)
  o = np.zeros((2, 3), np.float32)
  a = np.array([[0.2, 0.0], [0.4, 0.0]], np.float32)
  profile = module.tail_gap_profile(at, o, a, [-0.2, 0.0, 0.8])
  assert list(profile) == [-0.2, 0.0, 0.8]
  assert np.allclose(list(profile.values()), [1.0, 3.0, 10.0], atol=1e-5)
