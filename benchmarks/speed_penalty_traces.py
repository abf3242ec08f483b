"""The trade-off a speed-penalty rule offers a *learned* runner: its policy at several throttles, on the physics.

  python benchmarks/speed_penalty_traces.py --workdir=runs/learning/cheetah_run/d4pg_neutral_seed0 \
      --task=cheetah_run --throttles=1,0.8,0.7,0.6,0.4 --episodes=100 --out=benchmarks/results/speed_penalty_traces.json

A throttled policy acts ``a = throttle * pi(o)`` (pi: the run's deterministic policy, each action held for the run's
action repeat), so lower throttles give the slower, safer runners of the same gait. Each policy runs ``--episodes``
episodes of the plain task (``--task``, without the penalty) from seeded start states; the forward speed and reward of
every control step are recorded, and each rule of ``--rules`` is applied to them ``--draws`` times per episode
(``benchmarks/penalty_rules.py``: the same draw as the risky task's, which neither moves the physics nor is observed
by the policy). Printed per rule and throttle: the mean and CVaR-0.1 of the episode return and of the discounted
return from the start (the agent's discount per control step), and penalties per episode. A rule offers a
mean-for-tail trade-off when a faster policy has the higher mean but a lower CVaR-0.1.
"""
import os
import sys

from absl import app, flags
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import penalty_rules  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_string("workdir", None, "A run folder of launch/run.py (its latest checkpoint is the runner).")
flags.DEFINE_string("task", "cheetah_run", "The plain task the runner runs (same spec as the run's).")
flags.DEFINE_list("throttles", ["1", "0.8", "0.7", "0.6", "0.4"], "Action scales in (0, 1].")
flags.DEFINE_list("rules", ["3:0.004:-40", "2:0.05:-5", "3:0.0025:-60", "3:0.002:-80", "3:0.003:-50", "2:0.002:-80",
                            "2.5:0.0025:-60", "4:0.01:-20"],
                  "Penalty rules v_max:p:c; the first is cheetah_run_risky's (sdpg_control.envs.risky), the second "
                  "its rule before the retune.")
flags.DEFINE_integer("episodes", 100, "Episodes per throttle on the physics.")
flags.DEFINE_integer("draws", 20, "Penalty draws per recorded episode.")
flags.DEFINE_integer("seed", 12345, "Seed of the start states and the penalty draws.")
flags.DEFINE_string("out", "", "Write the traces' summary and the table as JSON here (and a .md beside it).")


def record(env, policy, params, throttle, episodes, repeat):
  """Forward speed and reward of every control step: two [episodes, T] arrays."""
  import jax
  speeds, rewards = [], []
  key = jax.random.PRNGKey(0)
  for _ in range(episodes):
    timestep, s, r = env.reset(), [], []
    while not timestep.last():
      action = throttle * np.asarray(policy(params, key, timestep.observation))
      for _ in range(repeat):
        timestep = env.step(action)
        s.append(penalty_rules.forward_speed(env.physics))
        r.append(float(timestep.reward))
        if timestep.last():
          break
    speeds.append(s)
    rewards.append(r)
  return np.array(speeds), np.array(rewards)


def main(argv):
  del argv
  import jax
  import risk
  from agents import runs
  from sdpg_control import envs, specs

  try:
    rules = [penalty_rules.parse_rule(text) for text in FLAGS.rules]
    throttles = [float(t) for t in FLAGS.throttles]
    if not all(0.0 < t <= 1.0 for t in throttles):
      raise ValueError(f"--throttles must lie in (0, 1], got {FLAGS.throttles}")
    saved, agent_config, builder = runs.read(FLAGS.workdir or "")
    env = envs.make_environment(FLAGS.task, FLAGS.seed)
    spec = specs.make_environment_spec(env)
    learner, path = runs.restore(FLAGS.workdir, builder, spec, runs.measure(saved))
  except (ValueError, envs.UnknownTaskError) as e:
    print(f"error: {e}", file=sys.stderr)
    sys.exit(2)
  repeat = saved["experiment"]["action_repeat"]
  discount = agent_config.discount ** (1.0 / repeat)  # per control step
  policy = jax.jit(builder.make_policy(spec, evaluation=True))
  params = learner.get_variables(["policy"])[0]
  cvar = risk.RiskMeasure("cvar", 0.1)
  rng = np.random.default_rng(FLAGS.seed)
  policies, table = [], []
  header = ("| rule v_max:p:c | throttle | mean speed (m/s) | fast steps | mean | CVaR-0.1 | discounted mean | "
            "discounted CVaR-0.1 | penalties / episode |")
  lines = [header, "|" + "---|" * 9]
  traces = {}
  for throttle in throttles:
    env = envs.make_environment(FLAGS.task, FLAGS.seed)
    traces[throttle] = record(env, policy, params, throttle, FLAGS.episodes, repeat)
    speed, reward = traces[throttle]
    policies.append({"throttle": throttle, "mean_speed": float(speed.mean()),
                     "speed_p10": float(np.percentile(speed, 10)), "speed_p90": float(np.percentile(speed, 90)),
                     "plain_return_mean": float(reward.sum(1).mean())})
    print(f"throttle {throttle:g}: mean speed {speed.mean():.2f} m/s, plain return {reward.sum(1).mean():.1f}",
          flush=True)
  for rule in rules:
    for throttle in throttles:
      speed, reward = traces[throttle]
      episode, discounted, hits = penalty_rules.penalised_returns(speed, reward, rule, discount, rng, FLAGS.draws)
      row = {"rule": str(rule), "throttle": throttle, "mean_speed": float(speed.mean()),
             "fast_step_fraction": float((speed > rule.v_max).mean()), "return_mean": float(episode.mean()),
             "return_cvar_0.1": float(cvar.from_samples(episode)), "discounted_mean": float(discounted.mean()),
             "discounted_cvar_0.1": float(cvar.from_samples(discounted)),
             "penalties_per_episode": float(hits.mean())}
      table.append(row)
      lines.append(f"| {rule} | {throttle:g} | {row['mean_speed']:.2f} | {row['fast_step_fraction']:.2f} | "
                   f"{row['return_mean']:.1f} | {row['return_cvar_0.1']:.1f} | {row['discounted_mean']:.2f} | "
                   f"{row['discounted_cvar_0.1']:.2f} | {row['penalties_per_episode']:.2f} |")
  print("\n".join(lines))
  if FLAGS.out:
    summary = {"command": "python " + " ".join(sys.argv), "checkpoint": path, "task": FLAGS.task,
               "action_repeat": repeat, "discount_per_control_step": discount, "episodes": FLAGS.episodes,
               "draws": FLAGS.draws, "seed": FLAGS.seed, "policies": policies, "rows": table}
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out, summary, "\n".join(lines) + "\n")


if __name__ == "__main__":
  app.run(main)
