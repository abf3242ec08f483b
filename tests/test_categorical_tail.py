"""benchmarks/critic_tail_stats.py (behind categorical_tail.py): the categorical CVaR artefact, checked by hand."""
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
