"""How much of a categorical critic's lower tail is the support's grid: the projection artefact, alone.

  python benchmarks/categorical_tail.py --out=benchmarks/results/categorical_tail.json

A return that is not random at all (r every step, forever) has a Dirac return distribution, and its CVaR-0.1 equals
its mean. A categorical critic cannot hold a Dirac off its atoms: rlax's L2 projection (D4PG's, C51's) splits the
target ``R + gamma^n z`` between the two atoms around it, and bootstrapping the n-step target through the projection
again and again (the distributional Bellman operator followed by the projection, iterated to its fixed point) leaves
a distribution whose CVaR-0.1 is below the mean even though nothing is random. That gap, ``mean - CVaR-0.1`` at the
fixed point, is printed for a grid of true values ``Q`` and for each support: the risk measure a CVaR actor climbs
is the true one minus this artefact, which rises with Q between two atoms and drops back at each atom (a
staircase with steps one atom spacing wide).

The mean is kept exactly (the L2 projection preserves it inside the support), so a neutral actor sees no artefact.
"""

from absl import app, flags
from critic_tail_stats import artefact, parse_support  # noqa: E402  (benchmarks/ is on sys.path as a script)
import numpy as np

import risk
from sdpg_control.experiments import sweep

FLAGS = flags.FLAGS
flags.DEFINE_list("supports", ["-150:250:51", "-150:250:101", "-150:250:201", "-50:200:51"],
                  "Supports vmin:vmax:num_atoms (D4PG's default first).")
flags.DEFINE_float("discount", 0.99, "Discount per agent step.")
flags.DEFINE_integer("n_step", 3, "n of the n-step target.")
flags.DEFINE_list("values", ["140", "160", "81"], "True values Q: first,last,count (an evenly spaced grid).")
flags.DEFINE_integer("iterations", 3000, "Applications of the projected Bellman operator.")
flags.DEFINE_string("risk", "cvar0.1", "The risk measure.")
flags.DEFINE_string("out", "", "Write the table as JSON here (and the markdown beside it).")


def main(argv):
  del argv
  try:
    supports = [(text, parse_support(text)) for text in FLAGS.supports]
    first, last, count = (float(FLAGS.values[0]), float(FLAGS.values[1]), int(FLAGS.values[2]))
  except (ValueError, IndexError) as e:
    raise app.UsageError(str(e))
  try:
    measure = risk.parse(FLAGS.risk)
  except ValueError as e:
    raise app.UsageError(f"--risk: {e}")
  if not isinstance(measure, risk.RiskMeasure):
    raise app.UsageError(f"--risk={FLAGS.risk!r}: one measure at one level (e.g. cvar0.1), not a range")
  values = np.linspace(first, last, count)
  rows = []
  for text, atoms in supports:
    out = artefact(atoms, values, measure, FLAGS.discount, FLAGS.n_step, FLAGS.iterations)
    gap = np.array(out["gap"])
    rows.append({"support": text, "spacing": float(atoms[1] - atoms[0]), "gap_min": float(gap.min()),
                 "gap_mean": float(gap.mean()), "gap_max": float(gap.max()), **out})
  lines = [f"Fixed point of the projected {FLAGS.n_step}-step Bellman operator (discount {FLAGS.discount}) for a "
           f"Dirac return at Q = {first:g}..{last:g} ({count} values); {measure} gap = mean - {measure}, "
           "nothing random:", "",
           "| support vmin:vmax:atoms | atom spacing | gap min | gap mean | gap max |",
           "|---|---|---|---|---|"]
  for row in rows:
    lines.append(f"| {row['support']} | {row['spacing']:.2f} | {row['gap_min']:.2f} | {row['gap_mean']:.2f} | "
                 f"{row['gap_max']:.2f} |")
  text = "\n".join(lines)
  print(text)
  if FLAGS.out:
    settings = {"discount": FLAGS.discount, "n_step": FLAGS.n_step, "iterations": FLAGS.iterations,
                "risk": str(measure)}
    sweep.write_result(FLAGS.out, {"settings": settings, "rows": rows}, text + "\n", indent=1)


if __name__ == "__main__":
  app.run(main)
