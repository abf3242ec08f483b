"""The scripted hold policies of ``point_mass_cliff`` and their trade-off table, without flags (so tests and other
scripts can import them beside any script's absl flags). ``benchmarks/cliff_scripted.py`` is the command line."""
import numpy as np

import risk
import penalty_rules  # noqa: E402  (the benchmarks folder is on sys.path when run as a script or loaded by the tests)
from sdpg_control.envs import risky


def band_rules(texts) -> list:
  """``--rules`` of the cliff scripts: each ``p:c`` text parsed (``penalty_rules.parse_band_rule``; a bad one raises
  ValueError naming it), or, with none given, the task's own rule ``[(prob, penalty)]``."""
  rules = [penalty_rules.parse_band_rule(text) for text in texts]
  if not rules:
    task = risky.CliffPointMass()
    rules = [(task.prob, task.penalty)]
  return rules


def hold_policy(x_target: float):
  """PD on x towards ``x_target`` and on y towards 0, both clipped to the actuators' [-1, 1]."""
  def policy(position, velocity):
    return np.clip([20.0 * (x_target - position[0]) - 2.0 * velocity[0], -20.0 * position[1] - 2.0 * velocity[1]],
                   -1.0, 1.0).astype(np.float32)
  return policy


def record(policy, episodes: int, seed: int = 0):
  """x positions and plain rewards [episodes, 500] of ``policy`` on point_mass_cliff with the slip off."""
  env = risky.point_mass_cliff_environment(seed, prob=0.0)
  xs, rewards = [], []
  for _ in range(episodes):
    timestep, x, r = env.reset(), [], []
    while not timestep.last():
      timestep = env.step(policy(timestep.observation["position"], timestep.observation["velocity"]))
      x.append(env.task.position(env.physics)[0])   # the reward (and the slip) read the position after the step
      r.append(float(timestep.reward))
    xs.append(x)
    rewards.append(r)
  return np.array(xs), np.array(rewards)


def rules_table(holds, rules, episodes, discount, draws, seed=0):
  """{rule: {"rows": {x*: row}, "best_mean": x*, "best_cvar": x*}} from one recording per policy."""
  recorded = {x: record(hold_policy(x), episodes, seed) for x in holds}
  cvar, rng, table = risk.RiskMeasure("cvar", 0.1), np.random.default_rng(seed), {}
  for p0, c in rules:
    rows = {}
    for x_target, (xs, rewards) in recorded.items():
      returns, discounted, hits = penalty_rules.hazard_penalised_returns(
          risky.CliffPointMass(prob=p0, penalty=c).slip_probability(xs), rewards, c, discount, rng, draws)
      rows[f"{x_target:g}"] = {
          "return_mean": float(returns.mean()), "return_cvar_0.1": float(cvar.from_samples(returns)),
          "discounted_mean": float(discounted.mean()), "discounted_cvar_0.1": float(cvar.from_samples(discounted)),
          "risk_events_per_episode": float(hits.mean()),
          "hazard_steps_per_episode": float((xs > risky.CliffPointMass.hazard_start).sum(1).mean()),
          "episodes": episodes, "draws": draws}
    best = lambda key: max(rows, key=lambda k: rows[k][key])
    table[f"{p0:g}:{c:g}"] = {"rows": rows, "best_mean": best("return_mean"), "best_cvar": best("return_cvar_0.1"),
                              "best_discounted_mean": best("discounted_mean"),
                              "best_discounted_cvar": best("discounted_cvar_0.1")}
  return table


def markdown(table) -> str:
  lines = ["| rule p0:c | hold x* | steps beyond x = 0.1 | mean return | CVaR-0.1 | discounted mean | "
           "discounted CVaR-0.1 | slips / episode |", "|---|---|---|---|---|---|---|---|"]
  for rule, entry in table.items():
    for x, row in entry["rows"].items():
      mark = ("**" if x in (entry["best_mean"], entry["best_cvar"]) else "")
      lines.append(f"| {rule} | {mark}{x}{mark} | {row['hazard_steps_per_episode']:.0f} | {row['return_mean']:.1f} | "
                   f"{row['return_cvar_0.1']:.1f} | {row['discounted_mean']:.2f} | "
                   f"{row['discounted_cvar_0.1']:.2f} | {row['risk_events_per_episode']:.2f} |")
  lines.append("")
  for rule, entry in table.items():
    m, v = entry["rows"][entry["best_mean"]], entry["rows"][entry["best_cvar"]]
    lines.append(f"- {rule}: best mean at x* = {entry['best_mean']} ({m['return_mean']:.1f} / {m['return_cvar_0.1']:.1f}"
                 f" / {m['risk_events_per_episode']:.2f}), best CVaR-0.1 at x* = {entry['best_cvar']} "
                 f"({v['return_mean']:.1f} / {v['return_cvar_0.1']:.1f} / {v['risk_events_per_episode']:.2f}): "
                 f"price {100 * (v['return_mean'] / m['return_mean'] - 1):+.1f}% of the mean, tail "
                 f"{v['return_cvar_0.1'] - m['return_cvar_0.1']:+.1f}; discounted: best mean at "
                 f"{entry['best_discounted_mean']}, best CVaR-0.1 at {entry['best_discounted_cvar']}")
  return "\n".join(lines) + "\n"


def held_return_to_go(x: float, prob: float, penalty: float, discount: float = 0.99, agent_steps: int = 250,
                      action_repeat: int = 2, samples: int = 20_000, seed: int = 0) -> np.ndarray:
  """Samples [samples] of the discounted return-to-go of a mass held at ``x`` for ``agent_steps`` agent steps.

  What the actor's objective sees at the hold: each agent step earns the sum of its ``action_repeat`` control steps'
  rewards (the task's reward at x, or ``penalty`` where a slip, of probability ``slip_probability(x)``, replaces it),
  discounted by ``discount`` per agent step (the recipe: 0.99, action repeat 2, 250 agent steps per episode). The
  number of slips per agent step is Binomial(action_repeat, p), so a return is
  ``r(x) action_repeat S - (r(x) - c) sum_k discount^k M_k`` with ``S = sum_k discount^k``.
  """
  task = risky.CliffPointMass(prob=prob, penalty=penalty)
  reward = float(np.clip((x - task.start[0]) / task.reward_span, 0.0, 1.0))
  p = float(task.slip_probability(x))
  weights = discount ** np.arange(agent_steps)
  slips = np.random.default_rng(seed).binomial(action_repeat, p, size=(samples, agent_steps))
  return reward * action_repeat * weights.sum() - (reward - penalty) * (slips @ weights)


def hold_objective_table(holds, rules, level: float = 0.1, **kwargs):
  """{rule "p0:c": {x: {"mean", "cvar", "slips_per_step"}}}: the mean and CVaR at ``level`` of
  :func:`held_return_to_go` at each hold (the flatness of the actor's objective around its optimum)."""
  cvar, table = risk.RiskMeasure("cvar", level), {}
  for p0, c in rules:
    rows = {}
    for x in holds:
      g = held_return_to_go(x, p0, c, **kwargs)
      rows[f"{x:g}"] = {"mean": float(g.mean()), "cvar": float(cvar.from_samples(g)),
                        "slip_probability": float(risky.CliffPointMass(prob=p0, penalty=c).slip_probability(x))}
    table[f"{p0:g}:{c:g}"] = rows
  return table
