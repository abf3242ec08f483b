"""benchmarks/tail_chain_stats.py (behind tail_chain.py): the one-state chain with a rare penalty, by hand."""
import numpy as np
import pytest

import benchmark_modules

chain_stats = benchmark_modules.load("tail_chain_stats.py", "tail_chain_stats")
Chain = chain_stats.Chain


def test_mean_by_hand():
  # 2 frames per step of 0.75, or -30 with p = 0.01: per step 2 (0.75 * 0.99 - 30 * 0.01) = 2 * 0.4425 = 0.885;
  # over 1 / (1 - 0.9) = 10 steps: 8.85.
  assert Chain(reward=0.75, penalty=-30.0, p=0.01, frames=2, gamma=0.9).mean() == pytest.approx(8.85)


def test_step_and_n_step_rewards_by_hand():
  never, always = Chain(1.0, -30.0, 0.0, 2, 0.5), Chain(1.0, -30.0, 1.0, 2, 0.5)
  rng = np.random.default_rng(0)
  assert np.all(chain_stats.step_rewards(never, rng, (3,)) == 2.0)     # 1 + 1
  assert np.all(chain_stats.step_rewards(always, rng, (3,)) == -60.0)  # -30 - 30
  # 3-step reward without slips: 2 + 0.5 * 2 + 0.25 * 2 = 3.5; discount 0.5^3 = 0.125.
  r, d = chain_stats.n_step_batch(never, rng, 4, 3)
  assert r.shape == d.shape == (4,) and np.allclose(r, 3.5) and np.allclose(d, 0.125)
  # Slip frequency: 2e5 frames at p = 0.1 -> 2e4 slips expected (std 134); per-step sums take 3 values.
  c = Chain(1.0, -30.0, 0.1, 2, 0.5)
  steps = chain_stats.step_rewards(c, rng, (100000,))
  assert set(np.unique(steps)) <= {2.0, -29.0, -60.0}
  assert abs((2 * np.sum(steps == -60.0) + np.sum(steps == -29.0)) - 20000) < 700


def test_cvar_and_true_returns():
  # Lowest ceil(0.1 * 20) = 2 of 0..19: (0 + 1) / 2; of 15 values ceil(1.5) = 2 as well.
  assert chain_stats.cvar(np.arange(20.0)[::-1], 0.1) == 0.5
  assert chain_stats.cvar(np.arange(15.0), 0.1) == 0.5
  # Without slips every return is the mean: 2 / (1 - 0.9) = 20, the rest past the horizon at its mean.
  c = Chain(1.0, -30.0, 0.0, 2, 0.9)
  g = chain_stats.true_returns(c, np.random.default_rng(0), 10, horizon=20)
  assert np.allclose(g, 20.0)
  # With slips the Monte-Carlo mean matches the formula (8.85, as above) within its error (std of G about 11: 0.1).
  c = Chain(0.75, -30.0, 0.01, 2, 0.9)
  g = chain_stats.true_returns(c, np.random.default_rng(1), 20000, horizon=200)
  assert abs(g.mean() - c.mean()) < 0.5 and chain_stats.cvar(g, 0.1) < c.mean() - 5


def test_the_steep_cliffs_hold():
  # x = 0.15: reward (0.15 + 0.25) / 0.53 = 0.7547; p = 0.01 (0.05 / 0.18)^2 = 0.01 * 0.07716 = 0.0007716.
  c = chain_stats.chain_at(0.15, frames=2, gamma=0.99)
  assert c.reward == pytest.approx(0.7547, abs=1e-4) and c.p == pytest.approx(0.0007716, abs=1e-7)
  assert c.penalty == -30.0 and c.frames == 2 and c.gamma == 0.99
  # x = 0.05: no slip; x = 0.30: p capped at 0.01, reward capped at 1.
  assert chain_stats.chain_at(0.05, 2, 0.99).p == 0.0
  far = chain_stats.chain_at(0.30, 2, 0.99)
  assert far.p == pytest.approx(0.01) and far.reward == 1.0


def test_the_chain_is_the_tasks_rule():
  from sdpg_control.envs import risky
  task = risky.CliffPointMass(**risky.STEEP_CLIFF_RULE)
  for x in (0.05, 0.12, 0.15, 0.2, 0.24, 0.3):
    c = chain_stats.chain_at(x, frames=2, gamma=0.99)
    assert c.p == pytest.approx(float(task.slip_probability(x)))
    assert c.penalty == task.penalty
    assert c.reward == pytest.approx(float(np.clip((x - task.start[0]) / task.reward_span, 0, 1)))


def test_n_step_reward_law_by_hand():
  # 1 frame per step, p = 0.1, gamma 0.5, 2 steps: values 1 + 0.5 = 1.5 (0.81), 1 - 4.5 = -3.5 (0.09),
  # -9 + 0.5 = -8.5 (0.09), -9 - 4.5 = -13.5 (0.01).
  values, probs = chain_stats.n_step_reward_law(Chain(1.0, -9.0, 0.1, 1, 0.5), 2)
  assert np.allclose(values, [-13.5, -8.5, -3.5, 1.5]) and np.allclose(probs, [0.01, 0.09, 0.09, 0.81])


def test_quantile_levels_by_hand():
  # Atoms 0, 1, 2 with weights 0.2, 0.3, 0.5: the 0.1-quantile is 0, the 0.2-quantile 0 (cumulative 0.2 reached),
  # the 0.25-quantile 1, the 0.9-quantile 2.
  assert list(chain_stats.huber_quantiles([2.0, 0.0, 1.0], [0.5, 0.2, 0.3], [0.1, 0.2, 0.25, 0.9], 0.0)) == [0, 0, 1, 2]
  # The Huber-quantile with a huge kappa is the expectile; at tau = 0.5 the mean: 0.3 + 1.0 = 1.3.
  assert chain_stats.huber_quantiles([2.0, 0.0, 1.0], [0.5, 0.2, 0.3], [0.5], 1e3)[0] == pytest.approx(1.3, abs=1e-6)


def test_a_slip_below_the_lowest_level_is_invisible_to_the_sample_critic():
  # One frame per step, reward 1, slip -9, gamma 0.5, 1-step targets, 2 samples at the levels 0.25 and 0.75.
  # p = 0.2 < 0.25: the fixed point is a point at the no-slip value 1 / (1 - 0.5) = 2 (its target: -9 + 0.5 * 2 = -8
  # with weight 0.2 and 1 + 0.5 * 2 = 2 with weight 0.8, whose 0.25- and 0.75-quantiles are both 2), while the true
  # mean is (0.8 - 1.8) / 0.5 = -2.
  blind = chain_stats.sample_fixed_point(Chain(1.0, -9.0, 0.2, 1, 0.5), n_step=1, num_samples=2)
  assert np.allclose(blind, [2.0, 2.0])
  # The same from a spread start: the projected operator is a contraction, one fixed point.
  assert np.allclose(chain_stats.sample_fixed_point(Chain(1.0, -9.0, 0.2, 1, 0.5), 1, 2, z0=[-20.0, 5.0]), [2, 2])
  # p = 0.3 > 0.25: samples (a, b) with target atoms -9 + a / 2, -9 + b / 2 (0.15 each), 1 + a / 2, 1 + b / 2 (0.35
  # each); cumulative 0.15, 0.30, 0.65, 1: a = -9 + b / 2 and b = 1 + b / 2, so b = 2 and a = -8.
  sees = chain_stats.sample_fixed_point(Chain(1.0, -9.0, 0.3, 1, 0.5), n_step=1, num_samples=2)
  assert np.allclose(sees, [-8.0, 2.0])


def test_measure_key():
  assert chain_stats.measure_key("cvar0.1") == "cvar_0.1"     # the column the fixed-point rows have always had
  assert chain_stats.measure_key("wang-0.75") == "wang_-0.75"
  assert chain_stats.measure_key("neutral") == "neutral"


def test_parse_chain_by_hand():
  chain = chain_stats.parse_chain("0.415:0.0017:-80", frames=1, gamma=0.99)
  assert (chain.reward, chain.p, chain.penalty, chain.frames, chain.gamma) == (0.415, 0.0017, -80.0, 1, 0.99)
  # mean = (0.415 * 0.9983 + (-80) * 0.0017) / (1 - 0.99) = (0.4142945 - 0.136) / 0.01 = 27.82945
  assert chain.mean() == pytest.approx(27.82945)
  with pytest.raises(ValueError, match=r"chain '0.4:-80' is not reward:p:penalty"):
    chain_stats.parse_chain("0.4:-80", frames=1, gamma=0.99)
  with pytest.raises(ValueError, match="p = 2 is not a probability"):
    chain_stats.parse_chain("0.4:2:-80", frames=1, gamma=0.99)


def test_law_cvar_by_hand():
  # The law of test_n_step_reward_law_by_hand: values -13.5, -8.5, -3.5, 1.5 with probabilities 0.01, 0.09, 0.09, 0.81.
  values, probs = [-13.5, -8.5, -3.5, 1.5], [0.01, 0.09, 0.09, 0.81]
  # alpha 0.1: (0.01 (-13.5) + 0.09 (-8.5)) / 0.1 = (-0.135 - 0.765) / 0.1 = -9.0.
  assert chain_stats.law_cvar(values, probs, 0.1) == pytest.approx(-9.0)
  # alpha 0.15: the third atom counts 0.05: (-0.9 + 0.05 (-3.5)) / 0.15 = -1.075 / 0.15 = -7.1667.
  assert chain_stats.law_cvar(values, probs, 0.15) == pytest.approx(-1.075 / 0.15)
  # alpha 0.005, inside the lowest atom: its value.
  assert chain_stats.law_cvar(values, probs, 0.005) == pytest.approx(-13.5)


def test_a_generator_at_rank_levels_loses_the_tail_one_at_noise_levels_keeps_it():
  # The mean level of a sample at noise level u among n: 1/(2n) + (1 - 1/n) u; n = 51, u = 0.5 -> 1/102 + 0.5 * 50/51
  # = 0.5 (the middle stays), u = 0 -> 1/102.
  assert chain_stats.generator_levels([0.0, 0.5], 51, "rank") == pytest.approx([1 / 102, 0.5])
  assert chain_stats.generator_levels([0.25], 51, "noise") == pytest.approx([0.25])
  with pytest.raises(ValueError, match="'rank' or 'noise'"):
    chain_stats.generator_levels([0.5], 51, "sorted")
  # The fixed target R: 0 with p = 0.02, else 10 (one frame of reward 10, slip reward 0). The grid's levels u_k =
  # (k + 1/2) / 1000. Noise levels: G(u_k) = 0 iff u_k <= 0.02, k = 0..19: 20 of 1000, the law's 2%, mean 9.8.
  # Rank levels: 0 iff 1/102 + (50/51) u_k <= 0.02, i.e. k + 1/2 <= (0.02 - 0.0098039) * 1000 * 51/50 = 10.4, k = 0..9:
  # 10 of 1000 (about p - 1/(2n)), mean 9.9.
  fixed = Chain(10.0, 0.0, 0.02, 1, 0.5)
  noise = chain_stats.generator_fixed_point(fixed, 1, 51, "noise", bootstrap=False)
  rank = chain_stats.generator_fixed_point(fixed, 1, 51, "rank", bootstrap=False)
  assert int(np.sum(noise == 0.0)) == 20 and noise.mean() == pytest.approx(9.8)
  assert int(np.sum(rank == 0.0)) == 10 and rank.mean() == pytest.approx(9.9)
  # Bootstrapped, reward 1 or -9 with p = 0.3, gamma 0.5: the true mean (0.7 - 2.7) / 0.5 = -4. At noise levels the
  # generator's fixed point is the true law (its mean to the grid's precision); at n = 2's rank levels (0.25 + u / 2)
  # it is squeezed into the law's middle half: mean above -1, nothing below -8.33 where the true law reaches -17.7.
  chain = Chain(1.0, -9.0, 0.3, 1, 0.5)
  noise = chain_stats.generator_fixed_point(chain, 1, 2, "noise")
  rank = chain_stats.generator_fixed_point(chain, 1, 2, "rank")
  assert noise.mean() == pytest.approx(-4.0, abs=0.01) and noise.min() < -17.0
  assert rank.mean() > -1.0 and rank.min() > -8.5


def test_generator_fixed_point_command_writes_both_level_rules(tmp_path):
  # The fixed target of one frame: 1, or -9 with p = 0.2. Noise levels on a grid of 1000: G = -9 on the levels up to
  # 0.2 (200 of them): mean 0.2 * -9 + 0.8 * 1 = -1, CVaR-0.1 -9 (the truth). Two samples' rank levels 0.25 + u / 2
  # never go below 0.25 > 0.2, so G = 1 everywhere: mean and CVaR-0.1 both 1. Bootstrapped (gamma 0.99, 1-step) the
  # truth's mean is -1 / (1 - 0.99) = -100; the rank levels stay blind, G = 1 / (1 - 0.99) = 100, and the noise
  # levels' fixed point is the truth's up to the grid's quantile projection, whose error adds up over the horizon of
  # 100 steps (measured: -87.96 on 100 levels, -98.15 on 1000, -99.45 on 4000).
  import json
  import os
  import subprocess
  import sys
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  out = tmp_path / "fixed_point.json"
  subprocess.run([sys.executable, os.path.join(root, "benchmarks", "generator_fixed_point.py"), "--chains=1:0.2:-9",
                  "--n_step=1", "--num_samples=2", "--kappas=0", "--grid=1000", "--episodes=2000", f"--out={out}"],
                 check=True, capture_output=True, text=True, timeout=300)
  rows = {(r["bootstrap"], r["levels"]): r for r in json.loads(out.read_text())["rows"]}
  assert rows[False, "noise"]["mean"] == pytest.approx(-1.0) and rows[False, "noise"]["cvar_0.1"] == pytest.approx(-9.0)
  assert rows[False, "rank"]["mean"] == pytest.approx(1.0) and rows[False, "rank"]["cvar_0.1"] == pytest.approx(1.0)
  assert rows[False, "noise"]["true_mean"] == pytest.approx(-1.0)
  assert rows[True, "noise"]["mean"] == pytest.approx(-98.15, abs=0.01)
  assert rows[True, "rank"]["mean"] == pytest.approx(100.0) and rows[True, "rank"]["cvar_0.1"] == pytest.approx(100.0)
  assert (tmp_path / "fixed_point.md").exists()
