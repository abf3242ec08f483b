"""The trade-off that ``point_mass_risky`` offers, measured with two scripted policies (no learning involved).

  python benchmarks/risky_tasks_scripted.py --episodes=200 --out=benchmarks/results/risky_tasks_scripted.json

Three policies of the kind a learner finds (each actuator moves the mass at most 0.1 m/s, so the actions saturate):
``straight`` pushes right, (1, 0), through the whole band; ``diagonal`` pushes (1, 1), which crosses the band's
upper corner; ``around`` pushes up, (u_x, 1), holding x back (u_x = 0 from x = -0.1) until the mass is above the
band (y > 0.245), then right. Printed: mean and CVaR-0.1 of the undiscounted and the discounted (0.995 per control
step) return from the start state, and risky events per episode. The trade-off the task must offer: the fastest
policy has the higher mean (episode and discounted, so a neutral agent prefers it), the way around the higher
CVaR-0.1.
"""
import json
import os

from absl import app, flags
import numpy as np

import risk
from sdpg_control import envs

FLAGS = flags.FLAGS
flags.DEFINE_integer("episodes", 200, "Episodes per policy.")
flags.DEFINE_float("discount", 0.995, "Discount per control step of the discounted return (0.995: the recipe's 0.99 "
                   "per agent step at action repeat 2).")
flags.DEFINE_string("out", "", "Write the table as JSON here.")

POLICIES = {
    "straight": lambda o: np.array([1.0, 0.0]),
    "diagonal": lambda o: np.array([1.0, 1.0]),
    "around": lambda o: np.array([1.0 if (o[1] > 0.245 or o[0] < -0.1) else 0.0, 1.0]),
}


def run_policy(policy, episodes, discount, seed=0):
  env = envs.make_environment("point_mass_risky", seed=seed)
  returns, discounted, risk_events = [], [], []
  for _ in range(episodes):
    timestep = env.reset()
    total = disc = 0.0
    factor = 1.0
    while not timestep.last():
      timestep = env.step(policy(timestep.observation).astype(np.float32))
      total += float(timestep.reward)
      disc += factor * float(timestep.reward)
      factor *= discount
    returns.append(total)
    discounted.append(disc)
    risk_events.append(envs.episode_risk_events(env))
  cvar = risk.RiskMeasure("cvar", 0.1)
  return {"return_mean": float(np.mean(returns)), "return_cvar_0.1": float(cvar.from_samples(np.array(returns))),
          "discounted_mean": float(np.mean(discounted)),
          "discounted_cvar_0.1": float(cvar.from_samples(np.array(discounted))),
          "risk_events_per_episode": float(np.mean(risk_events)), "episodes": episodes}


def main(argv):
  del argv
  table = {name: run_policy(policy, FLAGS.episodes, FLAGS.discount) for name, policy in POLICIES.items()}
  print("| policy | mean return | CVaR-0.1 | discounted mean | discounted CVaR-0.1 | risky events / episode |")
  print("|---|---|---|---|---|---|")
  for name, row in table.items():
    print(f"| {name} | {row['return_mean']:.1f} | {row['return_cvar_0.1']:.1f} | {row['discounted_mean']:.2f} | "
          f"{row['discounted_cvar_0.1']:.2f} | {row['risk_events_per_episode']:.2f} |")
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    with open(FLAGS.out, "w") as f:
      json.dump({"command": "python benchmarks/risky_tasks_scripted.py", "episodes": FLAGS.episodes,
                 "discount": FLAGS.discount, "policies": table}, f, indent=2)


if __name__ == "__main__":
  app.run(main)
