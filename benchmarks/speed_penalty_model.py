"""What a speed-penalty rule (``cheetah_run_risky`` / ``walker_run_risky``) implies for a policy that holds one speed.

  python benchmarks/speed_penalty_model.py --out=benchmarks/results/speed_penalty_model.json

No physics: a policy running at a constant forward speed v earns cheetah_run's reward min(v / 10, 1) at each of the
episode's T control steps, and above ``v_max`` each step's reward is replaced by the penalty c with probability p
(the rule of ``sdpg_control.envs.risky``). Episodes are drawn by Monte Carlo; printed for each rule and speed: the mean
and ``--measures`` (CVaR-0.1 by default; risk package specs) of the episode return and of the discounted return from
the start (``--discount`` per control step, the critic's objective), and the penalties per episode. A rule offers a
mean-for-tail trade-off when some speed above ``v_max`` has a higher mean than running at ``v_max`` but a lower
CVaR-0.1 (for the discounted return, the one the agents' critics model). Rules are ``v_max:p:c`` (the step rule) or
``v_max..v_full:p:c`` (the graded rule of ``cheetah_run_graded``: probability ``p ((v - v_max) / (v_full -
v_max))^2`` between them, ``p`` above ``v_full``). After each rule, the speed each objective prefers among
``--speeds``.

  python benchmarks/speed_penalty_model.py --rules=2.5..5:0.004:-80 --discount=0.99 --measures=cvar0.1,wang-0.75 \
      --speeds=2.5,3,3.25,3.5,3.75,4,4.25,4.5,5 --out=benchmarks/results/speed_penalty_model_graded.json
"""
import json
import os
import sys

from absl import app, flags
import numpy as np

import risk

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from penalty_rules import parse_rule  # noqa: E402
from tail_chain_stats import measure_key  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_list("rules", ["2:0.05:-5", "2:0.01:-25", "2:0.005:-40", "2:0.002:-50", "2:0.002:-80"],
                  "Penalty rules v_max:p:c; the first is the one sdpg_control.envs.risky uses today.")
flags.DEFINE_list("speeds", ["2", "3", "4", "5", "6", "8"], "Constant forward speeds v (m/s); v_max itself is safe.")
flags.DEFINE_integer("episodes", 20000, "Monte Carlo episodes per rule and speed.")
flags.DEFINE_integer("steps", 1000, "Control steps per episode T (cheetah: 1000).")
flags.DEFINE_float("discount", 0.995, "Discount per control step (0.995: the recipe's 0.99 per agent step at repeat 2, "
                   "until 2026-12-22; 0.99 at today's recipe, no action repeat).")
flags.DEFINE_list("measures", ["cvar0.1"], "Risk measures (risk package specs) of the episode and discounted returns, "
                  "columns return_<m> and discounted_<m> (cvar0.1: return_cvar_0.1).")
flags.DEFINE_integer("seed", 0, "Seed of the Monte Carlo draws.")
flags.DEFINE_string("out", "", "Write the table as JSON here.")


def constant_speed_returns(v, rule, episodes, steps, discount, rng):
  """Episode and discounted returns [episodes] and penalties per episode [episodes] of a policy holding speed v
  under ``rule`` (a ``penalty_rules.Rule``: the step or the graded rule)."""
  reward = min(v / 10.0, 1.0)
  p_v = float(rule.probability(v))
  hits = (rng.random((episodes, steps)) < p_v) if p_v > 0 else np.zeros((episodes, steps), bool)
  r = np.where(hits, rule.c, reward)                                     # [episodes, T]
  weights = discount ** np.arange(steps)
  return r.sum(1), r @ weights, hits.sum(1)


def main(argv):
  del argv
  measures = [risk.parse(m) for m in FLAGS.measures]
  keys = [measure_key(m) for m in FLAGS.measures]
  rng = np.random.default_rng(FLAGS.seed)
  table = []
  names = " | ".join(FLAGS.measures)
  print(f"| rule | v | mean | {names} | discounted mean | discounted {names.replace(' | ', ' | discounted ')} | "
        "penalties / episode |")
  print("|---|---|---|" + "---|" * (2 * len(keys)) + "---|---|")
  for rule in FLAGS.rules:
    parsed = parse_rule(rule)
    rows = []
    for v in (float(s) for s in FLAGS.speeds):
      episode, discounted, hits = constant_speed_returns(v, parsed, FLAGS.episodes, FLAGS.steps, FLAGS.discount,
                                                         rng)
      row = {"rule": rule, "v": v, "return_mean": float(episode.mean())}
      row.update({f"return_{k}": float(m.from_samples(episode)) for k, m in zip(keys, measures)})
      row["discounted_mean"] = float(discounted.mean())
      row.update({f"discounted_{k}": float(m.from_samples(discounted)) for k, m in zip(keys, measures)})
      row["penalties_per_episode"] = float(hits.mean())
      rows.append(row)
      print(f"| {rule} | {v:g} | {row['return_mean']:.1f} | "
            + " | ".join(f"{row[f'return_{k}']:.1f}" for k in keys)
            + f" | {row['discounted_mean']:.2f} | " + " | ".join(f"{row[f'discounted_{k}']:.2f}" for k in keys)
            + f" | {row['penalties_per_episode']:.2f} |")
    best = {k: max(rows, key=lambda r: r[f"discounted_{k}"])["v"] for k in ["mean"] + keys}
    print(f"{rule}: the speed each discounted objective prefers: "
          + ", ".join(f"{k} {v:g}" for k, v in best.items()))
    table.extend(rows)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    os.makedirs(os.path.dirname(os.path.abspath(FLAGS.out)), exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps({"command": "python " + " ".join(sys.argv), "episodes": FLAGS.episodes,
                                              "steps": FLAGS.steps, "discount": FLAGS.discount, "seed": FLAGS.seed,
                                              "measures": FLAGS.measures, "rows": table}, indent=2))


if __name__ == "__main__":
  app.run(main)
