"""Would more decisive actions pay, and does the critic know it? A learned policy at several pre-tanh gains.

  python benchmarks/action_gain_probe.py --workdir=runs/learning/cheetah_run/sdpg_neutral_seed0 \
      --gains=0.5,1,1.5,2,3 --episodes=5 --out=benchmarks/results/action_gain_probe/sdpg_cheetah_run.json

A gain c acts ``a = tanh(c u(o))`` where ``u`` is the policy's pre-tanh output (recovered as ``atanh`` of its action,
clipped to |a| <= 0.9999), each action held for the run's action repeat; c = 1 is the policy itself. Printed per
gain: the mean episode return over ``--episodes`` episodes of the run's task (seeded starts), and the critic's mean
predicted return at the states the c = 1 policy visits, with the action of gain c. If the return rises with c but the
critic's value falls, the critic misjudges the decisive actions (its action gradient points away from them); if both
rise, the critic knows and the actor has not followed its gradient (an optimisation problem); if both fall, the
policy's amplitude is right.
"""
import os
import sys

from absl import app, flags
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fixed_level_run  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_string("workdir", None, "A run folder of launch/run.py at a fixed risk level (its latest checkpoint).")
flags.DEFINE_list("gains", ["0.5", "1", "1.5", "2", "3"], "Pre-tanh gains c > 0.")
flags.DEFINE_integer("episodes", 5, "Episodes per gain.")
flags.DEFINE_integer("states", 512, "States of the c = 1 episodes at which the critic is queried.")
flags.DEFINE_integer("seed", 2024, "Seed of the start states and of the critic's noise.")
flags.DEFINE_string("out", "", "Write the table here as JSON (and a .md beside it).")


def with_gain(action, gain):
  """``tanh(gain * atanh(a))``: the action of the same pre-tanh output scaled by ``gain`` ([..., A])."""
  u = np.arctanh(np.clip(action, -0.9999, 0.9999))
  return np.tanh(gain * u).astype(np.float32)


def main(argv):
  del argv
  import jax
  from agents import runs
  from sdpg_control import envs
  from sdpg_control.experiments import sweep

  try:
    gains = [float(g) for g in FLAGS.gains]
    if not all(g > 0 for g in gains):
      raise ValueError(f"--gains must be > 0, got {FLAGS.gains}")
    opened = fixed_level_run.open_fixed_level_run(FLAGS.workdir, FLAGS.seed)
  except (ValueError, runs.RunFolderError, envs.UnknownTaskError) as e:
    print(f"error: {e}", file=sys.stderr)
    sys.exit(2)
  saved, task, spec, builder, learner, checkpoint = (opened.saved, opened.task, opened.spec, opened.builder,
                                                     opened.learner, opened.checkpoint)
  repeat = saved["experiment"]["action_repeat"]
  policy = jax.jit(builder.make_policy(spec, evaluation=True))
  params, critic_params = learner.get_variables(["policy", "critic"])
  key = jax.random.PRNGKey(0)

  def run(gain):
    env = envs.make_environment(task, FLAGS.seed)  # the same start states for every gain
    returns, observations = [], []
    for _ in range(FLAGS.episodes):
      timestep, total = env.reset(), 0.0
      while not timestep.last():
        observations.append(timestep.observation)
        action = with_gain(np.asarray(policy(params, key, timestep.observation)), gain)
        for _ in range(repeat):
          timestep = env.step(action)
          total += float(timestep.reward)
          if timestep.last():
            break
      returns.append(total)
    return np.array(returns), np.array(observations, np.float32)

  def critic_mean(observations, actions):
    dist = builder.return_distribution(spec, critic_params, observations, actions, FLAGS.seed)
    if dist.samples is not None:
      return float(np.mean(dist.samples))
    return float(np.mean(np.asarray(dist.probs) @ np.asarray(dist.atoms)))

  _, visited = run(1.0)
  rng = np.random.default_rng(FLAGS.seed)
  states = visited[rng.choice(len(visited), size=min(FLAGS.states, len(visited)), replace=False)]
  base = np.asarray(jax.vmap(lambda o: policy(params, key, o))(states))
  rows = []
  lines = ["| gain c | mean abs action | return mean | return min | critic mean at the visited states |",
           "|---|---|---|---|---|"]
  for gain in gains:
    returns, _ = run(gain)
    actions = with_gain(base, gain)
    row = {"gain": gain, "mean_abs_action": float(np.abs(actions).mean()), "return_mean": float(returns.mean()),
           "return_min": float(returns.min()), "critic_mean": critic_mean(states, actions)}
    rows.append(row)
    lines.append(f"| {gain:g} | {row['mean_abs_action']:.3f} | {row['return_mean']:.1f} | {row['return_min']:.1f} | "
                 f"{row['critic_mean']:.2f} |")
    print(lines[-1], flush=True)
  text = "\n".join(lines) + "\n"
  print(text)
  if FLAGS.out:
    summary = {"command": "python " + " ".join(sys.argv), "checkpoint": checkpoint, "task": task,
               "episodes": FLAGS.episodes, "states": len(states), "rows": rows}
    sweep.write_result(FLAGS.out, summary, text)


if __name__ == "__main__":
  app.run(main)
