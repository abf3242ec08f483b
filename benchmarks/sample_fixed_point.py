"""Why SDPG's critic misses a rare penalty: the fixed point of its projected Bellman operator, exactly, on the chain.

  python benchmarks/sample_fixed_point.py --holds=0.15,0.2 --n_steps=3,5 --num_samples=51,101,201 \
      --out=benchmarks/results/sample_fixed_point.json

SDPG's critic puts its n samples at the quantile levels of their ranks, ``tau_i = (2i - 1) / (2n)``, and the
quantile (Huber) loss moves each to the quantile of its target at that level. A slip whose probability within one
n-step transition is below the lowest level, ``1 / (2n)``, is then invisible: the target's lowest quantile is the
no-slip value, the critic stays a point there, and so it stays (the projected operator is a contraction, so that
point is its only fixed point; Dabney et al. 2018). This is the paper's rank levels (``quantile_levels=rank``) seen
as n samples at fixed levels; ``benchmarks/generator_fixed_point.py`` follows a generator of random noise under
either level rule, and with ``quantile_levels=noise`` the blind spot is gone. On the steep cliff's one-state chain of
a mass held at x
(``tail_chain_stats.chain_at``; the recipe's discount 0.99 per agent step, ``--action_repeat`` frames per agent step:
the recipe's 1 by default, 2 for the results made before 2026-12-22) this prints, per hold, n-step and sample
count, the slip probability per transition against 1 / (2n), the fixed point's mean and ``--measures`` (CVaR-0.1
by default; the risk package's sample measures) and the truth's (Monte-Carlo). ``--kappas``: the Huber thresholds
of the loss (0: the quantile loss; SDPG's default is 1, computed for the smallest sample count only, as it is
slow). No learning, no network: seconds.
"""
import os
import sys
import time

from absl import app, flags
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from tail_chain_stats import (chain_at, cvar, measure_key, n_step_reward_law, sample_fixed_point,  # noqa: E402
                              true_returns)

FLAGS = flags.FLAGS
flags.DEFINE_list("holds", ["0.15", "0.2"], "Hold positions x on the steep cliff.")
flags.DEFINE_list("n_steps", ["3", "5"], "n-step returns (the recipe: 3).")
flags.DEFINE_list("num_samples", ["51", "101", "201"], "Critic sample counts (the recipe: 51).")
flags.DEFINE_list("kappas", ["0", "1"], "Huber thresholds; kappa > 0 only at the smallest sample count.")
flags.DEFINE_integer("episodes", 100000, "Monte-Carlo episodes of the truth.")
flags.DEFINE_list("truth_only", [], "Risk measures (risk package specs, e.g. cvar0.1,wang-0.75): print only the "
                  "truth's mean and these measures per hold, no fixed point (the objective each actor would climb).")
flags.DEFINE_integer("action_repeat", None, "Frames per agent step (default: the recipe's, 1; the results made "
                     "before 2026-12-22 used 2).", lower_bound=1)
flags.DEFINE_list("measures", ["cvar0.1"], "Risk measures (risk package specs) of the fixed point and of the truth "
                  "reported beside the mean (e.g. cvar0.1,wang-0.75).")
flags.DEFINE_string("out", "", "JSON output (a .md table beside it).")

GAMMA = 0.99   # the recipe's discount per agent step


def frames() -> int:
  """--action_repeat, or the recipe's."""
  from sdpg_control.experiments.config import PRESETS
  return FLAGS.action_repeat or PRESETS["control"]["action_repeat"]


def truth_table(measures) -> tuple[str, list]:
  """--truth_only: per hold, the true return's mean and each measure (Monte-Carlo): (table, rows)."""
  import risk
  parsed = [risk.parse(m) for m in measures]
  lines = ["| hold x | slip p per frame | mean | " + " | ".join(measures) + " |", "|---|---|---|" + "---|" * len(measures)]
  rows = []
  for hold in (float(x) for x in FLAGS.holds):
    chain = chain_at(hold, frames(), GAMMA)
    z = np.sort(true_returns(chain, np.random.default_rng(0), FLAGS.episodes, horizon=1500))[None].astype(np.float32)
    values = [float(m.from_samples(z)[0]) for m in parsed]
    rows.append({"hold": hold, "action_repeat": chain.frames, "p": chain.p, "mean": float(z.mean()), **dict(zip(measures, values))})
    lines.append(f"| {hold} | {chain.p:.5f} | {z.mean():.2f} | " + " | ".join(f"{v:.2f}" for v in values) + " |")
  best = {m: max(rows, key=lambda r: r[m])["hold"] for m in ["mean"] + list(measures)}
  return "\n".join(lines) + "\n\nBest hold: " + ", ".join(f"{m} {x}" for m, x in best.items()) + "\n", rows


def values_text(row: dict, prefix: str, measures: dict) -> str:
  """``mean / measure / ...`` of a row's ``prefix`` columns (fixed_point or true), two decimals."""
  return " / ".join(f"{row[f'{prefix}_{k}']:.2f}" for k in ["mean"] + list(measures))


def main(argv):
  del argv
  import risk
  if FLAGS.truth_only:
    text, rows = truth_table(FLAGS.truth_only)
    print(text)
    if FLAGS.out:
      from sdpg_control.experiments import sweep
      sweep.write_result(FLAGS.out, {"command": "python " + " ".join(sys.argv),
                                     "date": time.strftime("%Y-%m-%d"), "rows": rows}, text)
    return
  measures = {measure_key(m): risk.parse(m) for m in FLAGS.measures}
  rows = []
  smallest = min(int(n) for n in FLAGS.num_samples)
  for hold in (float(x) for x in FLAGS.holds):
    chain = chain_at(hold, frames(), GAMMA)
    truth = true_returns(chain, np.random.default_rng(0), FLAGS.episodes, horizon=1500)
    truth_sorted = np.sort(truth)[None].astype(np.float32)
    # CVaR-0.1 of the truth as the committed tables have it (tail_chain_stats.cvar, float64); others from the risk
    # package (the same mean of the lowest tenth at the default 100000 episodes, to float32 precision).
    true_values = {f"true_{k}": (cvar(truth, 0.1) if k == "cvar_0.1" else float(m.from_samples(truth_sorted)[0]))
                   for k, m in measures.items()}
    for n_step in (int(k) for k in FLAGS.n_steps):
      values, probs = n_step_reward_law(chain, n_step)
      p_transition = 1.0 - float(probs[-1])   # the highest value is the one without a slip
      for n in (int(k) for k in FLAGS.num_samples):
        for kappa in (float(k) for k in FLAGS.kappas):
          if kappa > 0 and n != smallest:
            continue
          z = sample_fixed_point(chain, n_step, n, kappa)
          rows.append({"hold": hold, "action_repeat": chain.frames, "slip_p_per_frame": chain.p, "n_step": n_step, "num_samples": n,
                       "kappa": kappa, "slip_p_per_transition": p_transition, "lowest_level": 1.0 / (2 * n),
                       "fixed_point_mean": float(z.mean()),
                       **{f"fixed_point_{k}": float(m.from_samples(z[None].astype(np.float32))[0])
                          for k, m in measures.items()},
                       "no_slip_value": chain.frames * chain.reward / (1 - GAMMA),
                       "true_mean": float(truth.mean()), **true_values})
          r = rows[-1]
          print(f"x={hold} n_step={n_step} n={n} kappa={kappa}: p/transition {p_transition:.4f} vs 1/(2n) "
                f"{r['lowest_level']:.4f}; fixed point {values_text(r, 'fixed_point', measures)}, "
                f"truth {values_text(r, 'true', measures)}", flush=True)
  names = " / ".join(["mean"] + [m.replace("cvar0.1", "CVaR-0.1") for m in FLAGS.measures])
  lines = ["| hold x | n-step | samples n | Huber kappa | slip p per transition | 1 / (2n) | fixed point: "
           f"{names} | truth: {names} |", "|---|---|---|---|---|---|---|---|"]
  for r in rows:
    lines.append(f"| {r['hold']} | {r['n_step']} | {r['num_samples']} | {r['kappa']:g} | "
                 f"{r['slip_p_per_transition']:.4f} | {r['lowest_level']:.4f} | "
                 f"{values_text(r, 'fixed_point', measures)} | {values_text(r, 'true', measures)} |")
  text = "\n".join(lines) + "\n"
  print(text)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out, {"command": "python " + " ".join(sys.argv),
                                   "date": time.strftime("%Y-%m-%d"), "rows": rows}, text)


if __name__ == "__main__":
  app.run(main)
