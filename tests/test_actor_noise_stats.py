"""benchmarks/actor_noise_stats.py (actor_sample_noise.py's numbers): direction agreement of gradient draws, by hand."""
import numpy as np
import pytest

import benchmark_modules  # noqa: E402  (pytest puts tests/ on sys.path: no __init__.py there)


def load_module():
  return benchmark_modules.load("actor_noise_stats.py", "actor_noise_stats")


def test_direction_agreement_by_hand():
  module = load_module()
  # Two states, three draws of a 2-d gradient. Row 0: (1, 0), (1, 0), (0, 1): pair cosines 1, 0, 0. Row 1: (1, 1),
  # (2, 2), (1, 1): every pair 1. Pair means over rows: (1 + 1) / 2 = 1, (0 + 1) / 2 = 0.5, (0 + 1) / 2 = 0.5, so
  # draw vs draw = 2 / 3. Reference rows (1, 0) and (-1, -1): draw 1 gives (1 + -1) / 2 = 0, draw 2 the same, draw
  # 3 (0 + -1) / 2 = -0.5, so vs reference = (0 + 0 - 0.5) / 3 = -1 / 6.
  draws = [np.array([[1.0, 0.0], [1.0, 1.0]]), np.array([[1.0, 0.0], [2.0, 2.0]]), np.array([[0.0, 1.0], [1.0, 1.0]])]
  reference = np.array([[1.0, 0.0], [-1.0, -1.0]])
  pairwise, to_reference = module.direction_agreement(draws, reference)
  assert pairwise == pytest.approx(2.0 / 3.0)
  assert to_reference == pytest.approx(-1.0 / 6.0)
  with pytest.raises(ValueError, match="at least 2 draws, got 1"):
    module.direction_agreement(draws[:1], reference)
