"""The episode-level risk report: statistics of a vector of episode returns with bootstrap confidence intervals."""
from typing import Sequence

import numpy as np

from risk.spec import RiskMeasure

CVAR_LEVELS = (0.05, 0.1, 0.25)


def _statistics(returns: np.ndarray) -> dict[str, np.ndarray]:
  """Each statistic over the last axis of ``returns`` [..., N]."""
  stats = {
      "mean": returns.mean(-1),
      "std": returns.std(-1),
      "min": returns.min(-1),
      "median": np.median(returns, -1),
  }
  for alpha in CVAR_LEVELS:
    stats[f"cvar_{alpha:g}"] = np.asarray(RiskMeasure("cvar", alpha).from_samples(returns.astype(np.float64)))
  return stats


def episode_risk_report(returns: Sequence[float], confidence: float = 0.95, num_bootstrap: int = 2000,
                        seed: int = 0) -> dict:
  """Mean, std, min, median and CVaR at 0.05 / 0.1 / 0.25 of episode returns, each with a percentile-bootstrap CI.

  Returns ``{"num_episodes": N, "confidence": c, "stats": {name: {"value", "ci_low", "ci_high"}}}``. The bootstrap
  resamples the N episodes with replacement ``num_bootstrap`` times from a generator seeded with ``seed``. CVaR uses
  the fractional boundary weight of :func:`risk.distortions.cvar`: CVaR_0.05 is the mean of the lowest 5% of the
  empirical distribution, which is the worst episode alone when N <= 20.
  """
  x = np.asarray(returns, np.float64).reshape(-1)
  if x.size == 0:
    raise ValueError("episode_risk_report needs at least one episode return")
  if not 0.0 < confidence < 1.0:
    raise ValueError(f"confidence must be in (0, 1), got {confidence}")
  rng = np.random.default_rng(seed)
  resampled = x[rng.integers(0, x.size, size=(num_bootstrap, x.size))]
  point = _statistics(x)
  boot = _statistics(resampled)
  lo_q, hi_q = 100 * (1 - confidence) / 2, 100 * (1 + confidence) / 2
  stats = {}
  for name, value in point.items():
    lo, hi = np.percentile(boot[name], [lo_q, hi_q])
    stats[name] = {"value": float(value), "ci_low": float(lo), "ci_high": float(hi)}
  return {"num_episodes": int(x.size), "confidence": confidence, "num_bootstrap": num_bootstrap, "seed": seed,
          "stats": stats}


def format_report(report: dict) -> str:
  """The report as a readable fixed-width table."""
  c = int(round(100 * report["confidence"]))
  lines = [f"episode returns: {report['num_episodes']} episodes, {c}% bootstrap CI ({report['num_bootstrap']} "
           f"resamples, seed {report['seed']})",
           f"{'statistic':<12}{'value':>12}{'ci low':>12}{'ci high':>12}"]
  for name, s in report["stats"].items():
    lines.append(f"{name:<12}{s['value']:>12.2f}{s['ci_low']:>12.2f}{s['ci_high']:>12.2f}")
  return "\n".join(lines)
