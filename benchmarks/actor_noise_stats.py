"""How much an action gradient's direction depends on the noise draw (pure numpy; used by actor_sample_noise.py)."""
import itertools

import numpy as np


def row_cosines(g1, g2, eps: float = 1e-12):
  """Cosine between matching rows: g1, g2 [B, A] -> [B]."""
  g1, g2 = np.asarray(g1, np.float64), np.asarray(g2, np.float64)
  return np.sum(g1 * g2, -1) / (np.linalg.norm(g1, axis=-1) * np.linalg.norm(g2, axis=-1) + eps)


def direction_agreement(draws, reference):
  """``(mean cosine over pairs of draws, mean cosine of each draw with the reference)``, each averaged over rows.

  draws: a list of >= 2 arrays [B, A] (one gradient per state per independent noise draw); reference [B, A]."""
  if len(draws) < 2:
    raise ValueError(f"need at least 2 draws, got {len(draws)}")
  pairwise = [row_cosines(a, b).mean() for a, b in itertools.combinations(draws, 2)]
  to_reference = [row_cosines(d, reference).mean() for d in draws]
  return float(np.mean(pairwise)), float(np.mean(to_reference))
