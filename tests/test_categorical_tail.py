"""benchmarks/critic_tail_stats.py (behind categorical_tail.py and categorical_chain.py): the categorical CVaR
artefact, checked by hand."""
import os

import numpy as np
import pytest

import benchmark_modules
import risk

tail = benchmark_modules.load("critic_tail_stats.py", "critic_tail_stats")
ATOMS = np.linspace(-150.0, 250.0, 51)  # D4PG's default support: spacing 8, atoms ..., 82, 90, 98, ...
CVAR = risk.parse("cvar0.1")


def test_one_projection_of_a_dirac_off_the_atoms_by_hand():
  # One application from the Dirac at the atom 90 (the start), with gamma^n = 1 and the n-step reward -1: the target
  # is the Dirac at 89, which the L2 projection splits as (90 - 89) / 8 = 1/8 on 82 and 7/8 on 90. Its mean is
  # 82 / 8 + 90 * 7 / 8 = 10.25 + 78.75 = 89 (kept); its CVaR-0.1 is the lowest 0.1 of the mass, all on 82 (1/8 > 0.1).
  p = np.asarray(tail._iterate(ATOMS.astype(np.float32), np.eye(51, dtype=np.float32)[30], np.float32(-1.0),
                               np.float32(1.0), 1))
  assert ATOMS[29] == 82.0 and ATOMS[30] == 90.0
  np.testing.assert_allclose(p[29], 1 / 8, atol=1e-6)
  np.testing.assert_allclose(p[30], 7 / 8, atol=1e-6)
  np.testing.assert_allclose(p @ ATOMS, 89.0, atol=1e-4)
  np.testing.assert_allclose(float(CVAR.from_categorical(p, ATOMS)), 82.0, atol=1e-4)


def test_fixed_point_keeps_the_mean_and_its_gap_is_a_staircase_of_the_grid():
  out = tail.artefact(ATOMS, np.array([89.0, 90.0, 94.0]), CVAR, discount=0.99, n_step=3, iterations=3000)
  # The mean of a constant reward's return is kept exactly (the L2 projection preserves the mean in the support).
  np.testing.assert_allclose(out["mean"], [89.0, 90.0, 94.0], atol=1e-2)
  gap = np.array(out["gap"])
  # On an atom the Dirac is held: no gap. At 89 the fixed point keeps its mass on the two atoms around it (82 maps to
  # 82 + (1 - 0.99^3)(89 - 82) = 82.2, 90 to 89.97, each projected back mostly onto itself), and the kept mean 89
  # fixes it at 1/8 on 82 and 7/8 on 90: 1/8 > 0.1, so the CVaR-0.1 is 82 and the gap 89 - 82 = 7.
  np.testing.assert_allclose(gap[1], 0.0, atol=1e-3)
  np.testing.assert_allclose(gap[0], 7.0, atol=1e-2)
  assert 0.0 < gap[2] < 7.0  # in between: the staircase rises with Q between atoms


def test_a_finer_grid_shrinks_the_artefact():
  values = np.linspace(140.0, 148.0, 9)
  coarse = tail.artefact(ATOMS, values, CVAR, 0.99, 3, 3000)
  fine = tail.artefact(np.linspace(-150.0, 250.0, 201), values, CVAR, 0.99, 3, 3000)
  # The artefact is at most about a spacing (8 against 2); measured 7.00 and 1.75
  # (benchmarks/results/categorical_tail.md).
  assert max(coarse["gap"]) > 6.0 and max(fine["gap"]) < 2.0


@pytest.mark.parametrize("text", ["-150:250", "a:b:c", "250:-150:51", "-150:250:1", "-1:1:3:4"])
def test_malformed_supports_are_refused_by_name(text):
  with pytest.raises(ValueError, match=repr(text).replace("[", r"\[")):
    tail.parse_support(text)


SMALL = np.array([0.0, 10.0, 20.0])  # three atoms, spacing 10


def test_an_approach_chain_by_hand_one_step_targets():
  # gamma = 0.5, n = 1, three zero-reward steps s_0, s_1, s_2 before the goal s_3, whose return is 20 (reward 10
  # forever: 10 / (1 - 0.5) = 20, on an atom, so its fixed point is the Dirac at 20). Backwards: s_2's target is
  # 0 + 0.5 * 20 = 10 (an atom: a Dirac); s_1's is 0.5 * 10 = 5, split 1/2 on 0 and 1/2 on 10; s_0's maps 0 to 0 and
  # 10 to 5, the 5 split again: 1/2 + 1/4 = 3/4 on 0, 1/4 on 10. Mean 2.5 = the true 0.5^3 * 20; CVaR-0.1 0.
  probs = tail.approach(SMALL, [0.0, 0.0, 0.0], 20.0, discount=0.5, n_step=1, iterations=100)
  np.testing.assert_allclose(np.array(probs), [[0.75, 0.25, 0], [0.5, 0.5, 0], [0, 1, 0], [0, 0, 1]], atol=1e-6)
  np.testing.assert_allclose(tail.true_values([0.0, 0.0, 0.0], 20.0, 0.5), [2.5, 5.0, 10.0, 20.0])
  start = tail.chain_start(SMALL, [0.0, 0.0, 0.0], 20.0, 0.5, 1, 100)
  assert start == pytest.approx({"true": 2.5, "mean": 2.5, "cvar": 0.0}, abs=1e-5)


def test_an_approach_chain_by_hand_two_step_targets():
  # The same chain with n = 2 (gamma^2 = 0.25; past s_3 every state is the goal, reward 10): s_2's target is
  # r_2 + 0.5 r_3 + 0.25 z(s_3) = 0 + 5 + 0.25 * 20 = 10 (a Dirac); s_1's is 0 + 0 + 0.25 * 20 = 5 (z of s_3 again):
  # 1/2 on 0 and 10; s_0's is 0.25 z(s_2) = 2.5 from the Dirac at 10: 3/4 on 0, 1/4 on 10. The same distributions as
  # with n = 1, reached by other targets: s_1 and s_0 each bootstrap once, from s_3 and s_2.
  probs = tail.approach(SMALL, [0.0, 0.0, 0.0], 20.0, discount=0.5, n_step=2, iterations=100)
  np.testing.assert_allclose(np.array(probs), [[0.75, 0.25, 0], [0.5, 0.5, 0], [0, 1, 0], [0, 0, 1]], atol=1e-6)


def test_the_approach_artefact_grows_along_the_chain_and_a_finer_grid_shrinks_it():
  # 130 zero-reward steps before a goal worth 100 (true start 100 * 0.99^130 = 27.1), 3-step targets: D4PG's support
  # leaves a CVaR-0.1 of 8.1 at the start, 201 atoms 20.8 (benchmarks/results/categorical_chain.md); the mean is kept.
  coarse = tail.chain_start(ATOMS, np.zeros(130), 100.0, 0.99, 3, 3000)
  fine = tail.chain_start(np.linspace(-150.0, 250.0, 201), np.zeros(130), 100.0, 0.99, 3, 3000)
  np.testing.assert_allclose([coarse["true"], coarse["mean"], fine["mean"]], 100 * 0.99 ** 130, atol=0.05)
  assert coarse["cvar"] == pytest.approx(8.1, abs=0.1) and fine["cvar"] == pytest.approx(20.8, abs=0.1)
  assert tail.chain_start(ATOMS, np.zeros(25), 100.0, 0.99, 3, 3000)["cvar"] > coarse["cvar"] + 40  # 60.4: nearer


def test_categorical_chain_refuses_malformed_steps_by_name():
  import subprocess
  import sys
  script = os.path.join(benchmark_modules.BENCHMARKS, "categorical_chain.py")
  done = subprocess.run([sys.executable, script, "--approach_steps=10,x"], capture_output=True, text=True,
                        timeout=120)
  assert done.returncode != 0 and "--approach_steps=10,x" in done.stderr and "whole numbers" in done.stderr


def test_slip_free_rewards_by_hand():
  # Three episodes of 4 frames at action repeat 2 (2 agent steps each), the penalty -30: the second slips, so the
  # mean is over the first and third: agent step 0 pays (0.1 + 0.2) and (0.3 + 0.4), mean (0.3 + 0.7) / 2 = 0.5;
  # step 1 pays (0.5 + 0.5) and (1.0 + 1.0), mean (1.0 + 2.0) / 2 = 1.5.
  episodes = [[0.1, 0.2, 0.5, 0.5], [0.1, -30.0, 0.5, 0.5], [0.3, 0.4, 1.0, 1.0]]
  rewards, clean = tail.slip_free_rewards(episodes, -30.0, repeat=2)
  assert clean == 2
  np.testing.assert_allclose(rewards, [0.5, 1.5])
  assert tail.slip_free_rewards(episodes[1:2], -30.0, repeat=2) == (None, 0)
