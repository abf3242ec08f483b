"""The critic's spread at the end of a run, from its learner.csv, without flags (``benchmarks/critic_spread.py`` is
the command line)."""
import csv
import os

import numpy as np


def spread_row(workdir: str, last: int = 5) -> dict:
  """{run, env_steps, z_std, q_gap}: the mean over the last ``last`` rows of ``workdir``/learner.csv of ``z_std``
  (NaN where the agent does not log it) and of ``q_mean - q_risk``; env_steps of the last row."""
  with open(os.path.join(workdir, "learner.csv")) as f:
    rows = list(csv.DictReader(f))
  if not rows:
    raise ValueError(f"{workdir}/learner.csv has no rows")
  tail = rows[-last:]
  z_std = [float(r["z_std"]) for r in tail if r.get("z_std") not in (None, "")]
  return {"run": os.path.basename(os.path.normpath(workdir)), "env_steps": int(float(tail[-1]["env_steps"])),
          "z_std": float(np.mean(z_std)) if z_std else float("nan"),
          "q_gap": float(np.mean([float(r["q_mean"]) - float(r["q_risk"]) for r in tail]))}


def spread_markdown(rows) -> str:
  lines = ["| run | frames | critic's per-state spread (z_std) | q_mean - q_risk |", "|---|---|---|---|"]
  for r in rows:
    z = "-" if np.isnan(r["z_std"]) else f"{r['z_std']:.2f}"
    lines.append(f"| {r['run']} | {r['env_steps']} | {z} | {r['q_gap']:.2f} |")
  return "\n".join(lines) + "\n"
