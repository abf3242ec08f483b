"""How noisy is SDPG's actor gradient for a small risk level? Independent noise draws at the learned policy's states.

  python benchmarks/actor_sample_noise.py --workdir=runs/risk_tradeoff_recipe/point_mass_risky_sdpg_cvar0.1_seed1 \
      --samples=51,102,255,510 --out=benchmarks/results/actor_sample_noise/sdpg_cvar0.1_seed1.json

The actor of an SDPG run ascends ``d rho(z) / d a`` at ``a = pi(o)``, with ``z`` the critic's generated samples for
fresh noise (``num_samples`` n per generator, pooled over the generators). CVaR-0.1 of 2 x 51 samples rests on about
10 of them, so its gradient may be mostly noise. At the states the run's evaluation policy visits (``--episodes``
episodes from seeded starts), for each n of ``--samples`` this draws ``--draws`` independent noise sets and reports
(``actor_noise_stats.direction_agreement``): the mean cosine between two independent draws' gradients (1: the
direction does not depend on the draw), and the mean cosine of one draw's gradient with the gradient of
``--reference_samples`` samples (nearly the critic's own). The same for the mean's gradient, as the control. Only
SDPG: D4PG's categorical critic has no sampling noise.
"""
import os
import sys

from absl import app, flags
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import actor_noise_stats  # noqa: E402
import fixed_level_run  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_string("workdir", None, "An SDPG run folder of launch/run.py at a fixed risk level (its latest checkpoint).")
flags.DEFINE_list("samples", ["51", "102", "255", "510"], "Samples per generator to compare (the run's n first).")
flags.DEFINE_integer("reference_samples", 5100, "Samples per generator of the reference gradient.")
flags.DEFINE_integer("draws", 4, "Independent noise draws per sample count.")
flags.DEFINE_integer("episodes", 3, "Evaluation episodes whose states are used.")
flags.DEFINE_integer("states", 256, "States drawn from those episodes.")
flags.DEFINE_integer("seed", 2024, "Seed of the start states, the state choice and the noise.")
flags.DEFINE_string("out", "", "Write the table here as JSON (and a .md beside it).")


def main(argv):
  del argv
  import jax
  import jax.numpy as jnp
  from agents import runs
  from agents.sdpg.networks import sample_noise
  from sdpg_control import conditioning, envs
  from sdpg_control.experiments import sweep

  try:
    counts = [int(n) for n in FLAGS.samples]
    if not counts or min(counts) < 1 or FLAGS.reference_samples < 1 or FLAGS.draws < 2:
      raise ValueError(f"--samples and --reference_samples must be >= 1 and --draws >= 2, got {FLAGS.samples}, "
                       f"{FLAGS.reference_samples}, {FLAGS.draws}")
    opened = fixed_level_run.open_fixed_level_run(FLAGS.workdir, FLAGS.seed)
    if opened.saved["agent"] != "sdpg":
      raise ValueError(f"{FLAGS.workdir!r} is a {opened.saved['agent']} run; only SDPG's sample critic has sampling noise")
  except (ValueError, runs.RunFolderError, envs.UnknownTaskError) as e:
    print(f"error: {e}", file=sys.stderr)
    sys.exit(2)
  saved, agent_config, builder, measure, task, env, spec, learner, checkpoint = opened
  repeat = saved["experiment"]["action_repeat"]
  networks = builder.networks(spec)
  policy = jax.jit(builder.make_policy(spec, evaluation=True))
  params, critic_params = learner.get_variables(["policy", "critic"])
  key = jax.random.PRNGKey(0)

  observations = []
  for _ in range(FLAGS.episodes):
    timestep = env.reset()
    while not timestep.last():
      observations.append(timestep.observation)
      action = np.asarray(policy(params, key, timestep.observation))
      for _ in range(repeat):
        timestep = env.step(action)
        if timestep.last():
          break
  observations = np.asarray(observations, np.float32)
  rng = np.random.default_rng(FLAGS.seed)
  o = observations[rng.choice(len(observations), size=min(FLAGS.states, len(observations)), replace=False)]
  a = np.asarray(networks.policy_apply(params, o))

  @jax.jit
  def gradients(q):
    """d rho / d a and d mean / d a at (o, a) for noise q [B, n, d]: ([B, A], [B, A])."""
    z_of = lambda a: networks.critic_apply(critic_params, o, a, q)                         # [B, K n]
    g_risk = jax.grad(lambda a: jnp.sum(conditioning.risk_of_samples(measure, z_of(a), o)))(a)
    g_mean = jax.grad(lambda a: jnp.sum(jnp.mean(z_of(a), axis=-1)))(a)
    return g_risk, g_mean

  noise_key = jax.random.PRNGKey(FLAGS.seed)

  def draw(n, index):
    q = sample_noise(jax.random.fold_in(jax.random.fold_in(noise_key, n), index), (len(o), n, networks.noise_dim))
    return [np.asarray(g) for g in gradients(q)]

  reference = draw(FLAGS.reference_samples, 0)
  rows = []
  lines = [f"| samples per generator | pooled | {saved['risk']}: draw vs draw | vs {FLAGS.reference_samples} | "
           "mean: draw vs draw | mean: vs reference |", "|---|---|---|---|---|---|"]
  for n in counts:
    draws = [draw(n, 1 + k) for k in range(FLAGS.draws)]
    row = {"samples": n, "pooled": n * agent_config.num_critics}
    for which, name in ((0, "risk"), (1, "mean")):
      pairwise, to_reference = actor_noise_stats.direction_agreement([d[which] for d in draws], reference[which])
      row[f"{name}_draw_vs_draw"], row[f"{name}_vs_reference"] = pairwise, to_reference
    rows.append(row)
    lines.append(f"| {n} | {row['pooled']} | {row['risk_draw_vs_draw']:.3f} | {row['risk_vs_reference']:.3f} | "
                 f"{row['mean_draw_vs_draw']:.3f} | {row['mean_vs_reference']:.3f} |")
    print(lines[-1], flush=True)
  text = "\n".join(lines) + "\n"
  print(text)
  if FLAGS.out:
    summary = {"command": "python " + " ".join(sys.argv), "checkpoint": checkpoint, "task": task,
               "risk": saved["risk"], "states": len(o), "draws": FLAGS.draws,
               "reference_samples": FLAGS.reference_samples, "rows": rows}
    sweep.write_result(FLAGS.out, summary, text)


if __name__ == "__main__":
  app.run(main)
