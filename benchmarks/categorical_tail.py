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
import functools
import json
import os

from absl import app, flags
import jax
import jax.numpy as jnp
import numpy as np
import rlax

import risk

FLAGS = flags.FLAGS
flags.DEFINE_list("supports", ["-150:250:51", "-150:250:101", "-150:250:201", "-50:200:51"],
                  "Supports vmin:vmax:num_atoms (D4PG's default first).")
flags.DEFINE_float("discount", 0.99, "Discount per agent step.")
flags.DEFINE_integer("n_step", 3, "n of the n-step target.")
flags.DEFINE_list("values", ["140", "160", "81"], "True values Q: first:last:count (an evenly spaced grid).")
flags.DEFINE_integer("iterations", 3000, "Applications of the projected Bellman operator.")
flags.DEFINE_string("risk", "cvar0.1", "The risk measure.")
flags.DEFINE_string("out", "", "Write the table as JSON here (and the markdown beside it).")


def parse_support(text: str) -> np.ndarray:
  """``'vmin:vmax:num_atoms'`` -> the atoms [num_atoms]; a clear ValueError for anything else."""
  parts = text.split(":")
  try:
    vmin, vmax, k = float(parts[0]), float(parts[1]), int(parts[2])
    if len(parts) != 3:
      raise ValueError
  except (ValueError, IndexError):
    raise ValueError(f"support {text!r}: expected vmin:vmax:num_atoms, e.g. -150:250:51") from None
  if not vmin < vmax or k < 2:
    raise ValueError(f"support {text!r}: needs vmin < vmax and at least 2 atoms")
  return np.linspace(vmin, vmax, k)


def fixed_point(atoms: np.ndarray, value: float, discount: float, n_step: int, iterations: int) -> np.ndarray:
  """Probabilities [K] of the fixed point of ``p <- Pi(R + gamma^n z, p)`` for a constant reward r with
  ``r / (1 - gamma) = value`` (so the true return is the Dirac at ``value``); Pi is rlax's L2 projection."""
  gamma_n = discount ** n_step
  r_n = value * (1.0 - gamma_n)  # the n-step reward sum of a constant reward whose return is `value`
  atoms = jnp.asarray(atoms, jnp.float32)
  p = jnp.zeros(atoms.shape).at[jnp.argmin(jnp.abs(atoms - value))].set(1.0)
  return np.asarray(_iterate(atoms, p, jnp.float32(r_n), jnp.float32(gamma_n), iterations), np.float64)


@functools.partial(jax.jit, static_argnums=4)
def _iterate(atoms, p, r_n, gamma_n, iterations):
  step = lambda _, p: rlax.categorical_l2_project(r_n + gamma_n * atoms, p, atoms)
  return jax.lax.fori_loop(0, iterations, step, p)


def artefact(atoms: np.ndarray, values: np.ndarray, measure, discount: float, n_step: int,
             iterations: int) -> dict:
  """For each true value: the fixed point's mean and its measure; the gap mean - measure [V]."""
  means, risks = [], []
  for v in values:
    p = fixed_point(atoms, float(v), discount, n_step, iterations)
    means.append(float(p @ atoms))
    risks.append(float(measure.from_categorical(np.asarray(p, np.float32), np.asarray(atoms, np.float32))))
  means, risks = np.array(means), np.array(risks)
  return {"values": [float(v) for v in values], "mean": means.tolist(), "risk": risks.tolist(),
          "gap": (means - risks).tolist()}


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
    os.makedirs(os.path.dirname(os.path.abspath(FLAGS.out)), exist_ok=True)
    for path, content in ((FLAGS.out, json.dumps({"settings": settings, "rows": rows}, indent=1)),
                          (os.path.splitext(FLAGS.out)[0] + ".md", text + "\n")):
      with open(path + ".tmp", "w") as f:
        f.write(content)
      os.replace(path + ".tmp", path)


if __name__ == "__main__":
  app.run(main)
