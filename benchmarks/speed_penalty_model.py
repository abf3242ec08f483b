"""What a speed-penalty rule (``cheetah_run_risky`` / ``walker_run_risky``) implies for a policy that holds one speed.

  python benchmarks/speed_penalty_model.py --out=benchmarks/results/speed_penalty_model.json

No physics: a policy running at a constant forward speed v earns cheetah_run's reward min(v / 10, 1) at each of the
episode's T control steps, and above ``v_max`` each step's reward is replaced by the penalty c with probability p
(the rule of ``sdpg_control.envs.risky``). Episodes are drawn by Monte Carlo; printed for each rule and speed: the mean
and CVaR-0.1 of the episode return and of the discounted return from the start (``--discount`` per control step, the
critic's objective), and the penalties per episode. A rule offers a mean-for-tail trade-off when some speed above
``v_max`` has a higher mean than running at ``v_max`` but a lower CVaR-0.1 (for the discounted return, the one the
agents' critics model). Rules are ``v_max:p:c``.
"""
import json
import os

from absl import app, flags
import numpy as np

import risk

FLAGS = flags.FLAGS
flags.DEFINE_list("rules", ["2:0.05:-5", "2:0.01:-25", "2:0.005:-40", "2:0.002:-50", "2:0.002:-80"],
                  "Penalty rules v_max:p:c; the first is the one sdpg_control.envs.risky uses today.")
flags.DEFINE_list("speeds", ["2", "3", "4", "5", "6", "8"], "Constant forward speeds v (m/s); v_max itself is safe.")
flags.DEFINE_integer("episodes", 20000, "Monte Carlo episodes per rule and speed.")
flags.DEFINE_integer("steps", 1000, "Control steps per episode T (cheetah: 1000).")
flags.DEFINE_float("discount", 0.995, "Discount per control step (the recipe's 0.99 per agent step at repeat 2).")
flags.DEFINE_integer("seed", 0, "Seed of the Monte Carlo draws.")
flags.DEFINE_string("out", "", "Write the table as JSON here.")


def constant_speed_returns(v, v_max, p, c, episodes, steps, discount, rng):
  """Episode and discounted returns [episodes] and penalties per episode [episodes] of a policy holding speed v."""
  reward = min(v / 10.0, 1.0)
  hits = (rng.random((episodes, steps)) < p) if v > v_max else np.zeros((episodes, steps), bool)
  r = np.where(hits, c, reward)                                     # [episodes, T]
  weights = discount ** np.arange(steps)
  return r.sum(1), r @ weights, hits.sum(1)


def main(argv):
  del argv
  cvar = risk.RiskMeasure("cvar", 0.1)
  rng = np.random.default_rng(FLAGS.seed)
  table = []
  print("| rule v_max:p:c | v | mean | CVaR-0.1 | discounted mean | discounted CVaR-0.1 | penalties / episode |")
  print("|---|---|---|---|---|---|---|")
  for rule in FLAGS.rules:
    v_max, p, c = (float(x) for x in rule.split(":"))
    for v in (float(s) for s in FLAGS.speeds):
      episode, discounted, hits = constant_speed_returns(v, v_max, p, c, FLAGS.episodes, FLAGS.steps,
                                                         FLAGS.discount, rng)
      row = {"rule": rule, "v": v, "return_mean": float(episode.mean()),
             "return_cvar_0.1": float(cvar.from_samples(episode)), "discounted_mean": float(discounted.mean()),
             "discounted_cvar_0.1": float(cvar.from_samples(discounted)),
             "penalties_per_episode": float(hits.mean())}
      table.append(row)
      print(f"| {rule} | {v:g} | {row['return_mean']:.1f} | {row['return_cvar_0.1']:.1f} | "
            f"{row['discounted_mean']:.2f} | {row['discounted_cvar_0.1']:.2f} | {row['penalties_per_episode']:.2f} |")
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    tmp = FLAGS.out + ".tmp"
    with open(tmp, "w") as f:
      json.dump({"command": "python benchmarks/speed_penalty_model.py", "episodes": FLAGS.episodes,
                 "steps": FLAGS.steps, "discount": FLAGS.discount, "seed": FLAGS.seed, "rows": table}, f, indent=2)
    os.replace(tmp, FLAGS.out)


if __name__ == "__main__":
  app.run(main)
