"""The trade-off that ``point_mass_risky`` offers, measured with two scripted policies (no learning involved).

  python benchmarks/risky_tasks_scripted.py --episodes=200 --out=benchmarks/results/risky_tasks_scripted.json

Three policies of the kind a learner finds (each actuator moves the mass at most 0.1 m/s, so the actions saturate):
``straight`` pushes right, (1, 0), through the whole band; ``diagonal`` pushes (1, 1), which crosses the band's
upper corner; ``around`` pushes up, (u_x, 1), holding x back (u_x = 0 from x = -0.1) until the mass is above the
band (y > 0.245), then right. Printed: mean and CVaR-0.1 of the undiscounted and the discounted (0.995 per control
step) return from the start state, and risky events per episode. The trade-off the task must offer: the fastest
policy has the higher mean (episode and discounted, so a neutral agent prefers it), the way around the higher
CVaR-0.1.

  python benchmarks/risky_tasks_scripted.py --rules=0.005:-60,0.03:-20 --out=benchmarks/results/point_mass_rules.json

``--rules`` (``p:c`` items) measures candidate penalty rules instead of the task's own: each policy's trajectories are
recorded once on the task with its penalty off (the draw never moves the mass and is not observed), and every rule
draws its penalties on the recorded band steps, ``--draws`` times per episode (``penalty_rules``); the task's own
rule, 0.005:-60, reproduces the first table within the draws' noise.
"""

from absl import app, flags
import numpy as np

import risk
import penalty_rules  # noqa: E402  (the benchmarks folder is on sys.path when run as a script)
from sdpg_control import envs
from sdpg_control.envs import risky

FLAGS = flags.FLAGS
flags.DEFINE_integer("episodes", 200, "Episodes per policy.")
flags.DEFINE_float("discount", 0.995, "Discount per control step of the discounted return (0.995: the recipe's 0.99 "
                   "per agent step at action repeat 2).")
flags.DEFINE_string("out", "", "Write the table as JSON here.")
flags.DEFINE_list("rules", [], "Candidate point_mass_risky rules p:c (e.g. 0.01:-100); empty: the task's own, live.")
flags.DEFINE_integer("draws", 20, "Penalty draws per recorded episode under --rules.")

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


def record_policy(policy, episodes, seed=0):
  """Plain rewards and band indicators [episodes, T] of ``policy`` on point_mass_risky with its penalty off."""
  env = risky.point_mass_risky_environment(seed, prob=0.0)
  rewards, band = [], []
  for _ in range(episodes):
    timestep, r, b = env.reset(), [], []
    while not timestep.last():
      timestep = env.step(policy(timestep.observation["position"]))
      r.append(float(timestep.reward))
      b.append(env.task.in_band(env.physics))
    rewards.append(r)
    band.append(b)
  return np.array(rewards), np.array(band)


def rules_table(rules, episodes, discount, draws, seed=0):
  """{rule: {policy: row}} with the same columns as the live table, from one recording per policy."""
  recorded = {name: record_policy(policy, episodes, seed) for name, policy in POLICIES.items()}
  cvar, rng, table = risk.RiskMeasure("cvar", 0.1), np.random.default_rng(seed), {}
  for p, c in rules:
    rows = {}
    for name, (rewards, band) in recorded.items():
      returns, discounted, hits = penalty_rules.masked_penalised_returns(band, rewards, p, c, discount, rng, draws)
      rows[name] = {"return_mean": float(returns.mean()), "return_cvar_0.1": float(cvar.from_samples(returns)),
                    "discounted_mean": float(discounted.mean()),
                    "discounted_cvar_0.1": float(cvar.from_samples(discounted)),
                    "risk_events_per_episode": float(hits.mean()), "band_steps_per_episode": float(band.sum(1).mean()),
                    "episodes": episodes, "draws": draws}
    table[f"{p:g}:{c:g}"] = rows
  return table


def rules_markdown(table) -> str:
  lines = ["| rule p:c | policy | band steps / ep | mean return | CVaR-0.1 | discounted mean | discounted CVaR-0.1 | "
           "risky events / episode |", "|---|---|---|---|---|---|---|---|"]
  for rule, rows in table.items():
    for name, row in rows.items():
      lines.append(f"| {rule} | {name} | {row['band_steps_per_episode']:.1f} | {row['return_mean']:.1f} | "
                   f"{row['return_cvar_0.1']:.1f} | {row['discounted_mean']:.2f} | {row['discounted_cvar_0.1']:.2f} | "
                   f"{row['risk_events_per_episode']:.2f} |")
  return "\n".join(lines) + "\n"


def main_rules():
  try:
    rules = [penalty_rules.parse_band_rule(text) for text in FLAGS.rules]
  except ValueError as e:
    raise app.UsageError(f"--rules: {e}")
  table = rules_table(rules, FLAGS.episodes, FLAGS.discount, FLAGS.draws)
  command = (f"python benchmarks/risky_tasks_scripted.py --rules={','.join(FLAGS.rules)} --episodes={FLAGS.episodes} "
             f"--draws={FLAGS.draws}")
  print(rules_markdown(table))
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out, {"command": command, "episodes": FLAGS.episodes, "draws": FLAGS.draws,
                                   "discount": FLAGS.discount, "rules": table},
                       f"Command: `{command}` (discounted at {FLAGS.discount} per control step)\n\n"
                       + rules_markdown(table))


def main(argv):
  del argv
  if FLAGS.rules:
    return main_rules()
  table = {name: run_policy(policy, FLAGS.episodes, FLAGS.discount) for name, policy in POLICIES.items()}
  task = envs.make_environment("point_mass_risky", seed=0).task
  lines = ["| policy | mean return | CVaR-0.1 | discounted mean | discounted CVaR-0.1 | risky events / episode |",
           "|---|---|---|---|---|---|"]
  for name, row in table.items():
    lines.append(f"| {name} | {row['return_mean']:.1f} | {row['return_cvar_0.1']:.1f} | {row['discounted_mean']:.2f} | "
                 f"{row['discounted_cvar_0.1']:.2f} | {row['risk_events_per_episode']:.2f} |")
  print("\n".join(lines))
  if FLAGS.out:
    command = f"python benchmarks/risky_tasks_scripted.py --episodes={FLAGS.episodes}"
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out, {"command": command, "episodes": FLAGS.episodes, "discount": FLAGS.discount,
                                   "rule": {"prob": task.prob, "penalty": task.penalty}, "policies": table},
                       f"Command: `{command}` (point_mass_risky: in the band the reward is replaced by {task.penalty:g} "
                       f"with p = {task.prob:g}; discounted at {FLAGS.discount} per control step)\n\n"
                       + "\n".join(lines) + "\n")


if __name__ == "__main__":
  app.run(main)
