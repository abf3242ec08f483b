"""Where SDPG's loss takes a flexible generator on a one-state chain: the paper's rank levels against noise levels.

  python benchmarks/generator_fixed_point.py --chains=0.415:0.0017:-80 --n_step=10 \
      --out=benchmarks/results/generator_fixed_point_graded.json

A generator G(q) draws its n samples from random noise; the paper's loss regresses the i-th smallest at level
(2i - 1) / (2n), so a sample at noise level u = Phi(q) is regressed, on average over the rank it happens to take, at
1/(2n) + (1 - 1/n) u (``tail_chain_stats.generator_levels``); ``quantile_levels=noise`` regresses it at u. For each
chain (``reward:p:penalty`` per frame, as ``tail_chain.py --chains``), level rule and Huber threshold, this prints the
law G converges to (``tail_chain_stats.generator_fixed_point``: its quantile function on ``--grid`` levels) as mean /
CVaR-0.1, on the fixed target (the n-step reward's law: ``tail_chain.py --bootstrap=false``) and bootstrapped (the
distributional Bellman fixed point, the Huber threshold 0 only: the threshold's bisection over the target's
``V x grid`` atoms is too slow), beside the truth. No network, no learning: what the loss itself asks for. The grid's
quantile projection adds up over the effective horizon (1 / (1 - gamma^n) steps: about 10.5 at 10-step targets, where
1000 levels put the noise rule's bootstrapped mean within 0.1 of the truth's; tests/test_tail_chain.py has a
100-step case).
"""
import os
import sys
import time

from absl import app, flags
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from tail_chain_stats import (cvar, generator_fixed_point, law_cvar, n_step_reward_law, parse_chain,  # noqa: E402
                              true_returns)

FLAGS = flags.FLAGS
flags.DEFINE_list("chains", ["0.415:0.0017:-80"], "One-state chains, reward:p:penalty per frame.")
flags.DEFINE_integer("n_step", 10, "n-step targets.", lower_bound=1)
flags.DEFINE_integer("num_samples", 51, "n, the generator's samples per transition.", lower_bound=1)
flags.DEFINE_list("levels", ["rank", "noise"], "Level rules: rank (the paper) and/or noise.")
flags.DEFINE_list("kappas", ["0", "1"], "Huber thresholds of the fixed target (bootstrapped: 0 only).")
flags.DEFINE_integer("grid", 1000, "Noise levels the generator's quantile function is kept at.", lower_bound=10)
flags.DEFINE_integer("episodes", 100000, "Monte-Carlo episodes of the bootstrapped truth.")
flags.DEFINE_string("out", "", "JSON output (a .md table beside it).")

GAMMA = 0.99   # the recipe's discount per agent step
ALPHA = 0.1


def law_of(z: np.ndarray) -> tuple[float, float]:
  """Mean and CVaR-0.1 of a quantile function on equally spaced levels, [grid] ascending."""
  return float(z.mean()), float(z[:max(1, int(round(ALPHA * len(z))))].mean())


def main(argv):
  del argv
  rows = []
  for text in FLAGS.chains:
    chain = parse_chain(text, 1, GAMMA)
    values, probs = n_step_reward_law(chain, FLAGS.n_step)
    truth = true_returns(chain, np.random.default_rng(0), FLAGS.episodes, horizon=1500)
    truths = {False: (float(values @ probs), law_cvar(values, probs, ALPHA)),
              True: (float(truth.mean()), cvar(truth, ALPHA))}
    for bootstrap in (False, True):
      for kappa in (float(k) for k in FLAGS.kappas):
        if bootstrap and kappa > 0:
          continue
        for levels in FLAGS.levels:
          start = time.time()
          mean, tail = law_of(generator_fixed_point(chain, FLAGS.n_step, FLAGS.num_samples, levels, kappa,
                                                    bootstrap=bootstrap, grid=FLAGS.grid))
          rows.append({"chain": text, "n_step": FLAGS.n_step, "num_samples": FLAGS.num_samples, "levels": levels,
                       "kappa": kappa, "bootstrap": bootstrap, "mean": mean, "cvar_0.1": tail,
                       "true_mean": truths[bootstrap][0], "true_cvar_0.1": truths[bootstrap][1],
                       "seconds": time.time() - start})
          print(f"{text} bootstrap={bootstrap} kappa={kappa:g} {levels}: {mean:.2f} / {tail:.2f} "
                f"(truth {truths[bootstrap][0]:.2f} / {truths[bootstrap][1]:.2f})", flush=True)
  lines = ["| chain | target | Huber kappa | levels | generator's fixed point: mean / CVaR-0.1 | truth: mean / CVaR-0.1 |",
           "|---|---|---|---|---|---|"]
  for r in rows:
    target = f"bootstrapped, {r['n_step']}-step" if r["bootstrap"] else f"fixed: the {r['n_step']}-step reward"
    lines.append(f"| {r['chain']} | {target} | {r['kappa']:g} | {r['levels']} | {r['mean']:.2f} / {r['cvar_0.1']:.2f} | "
                 f"{r['true_mean']:.2f} / {r['true_cvar_0.1']:.2f} |")
  text = "\n".join(lines) + "\n"
  print(text)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out, {"command": "python " + " ".join(sys.argv),
                                   "date": time.strftime("%Y-%m-%d"), "rows": rows}, text)


if __name__ == "__main__":
  app.run(main)
