"""Does an SDPG critic's generator bend its noise into a tail, or only shift and scale it?

  python benchmarks/generator_shape.py \
      --workdirs=runs/risk_tradeoff_ar1_both/point_mass_cliff_steep_sdpg_cvar0.1_seed0 --states=8 \
      --out=benchmarks/results/generator_shape.json

For each SDPG run folder (its latest checkpoint) the evaluation policy runs one episode of the run's own task;
at ``--states`` agent steps spread evenly over it, each generator's samples at (o, pi(o)) are read on a fine noise
grid (``critic_tail_stats.noise_grid``: for scalar noise the normal's quantiles at ``--levels`` midpoints, so the
sorted samples are the generator's quantile function) and ``critic_tail_stats.affine_share`` gives the share of their
variance an affine map of the noise explains. A generator at 1 is a normal critic: its samples are the noise
shifted and scaled, symmetric about the mean, and its CVaR-0.1 is the mean minus 1.75 standard deviations
(phi(1.2816) / 0.1 = 0.17550 / 0.1 = 1.755), whatever the task's tail. Risky tasks' return distributions are
skewed (most episodes miss the penalty), so a critic that has learned one bends its noise.
"""
import os
import sys

from absl import app, flags
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from critic_tail_stats import generator_rows, load_run, noise_grid, visited  # noqa: E402
from tradeoff_stats import config_changes  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_list("workdirs", [], "SDPG run folders.")
flags.DEFINE_integer("states", 8, "Agent steps read per run, spread evenly over one evaluation episode.", lower_bound=1)
flags.DEFINE_integer("levels", 2001, "Noise grid size.", lower_bound=10)
flags.DEFINE_integer("seed", 0, "Seed of the start state (and of the noise draws when the noise has dim > 1).")
flags.DEFINE_string("out", "", "Write the rows as JSON here (and a .md beside it).")

ALPHA = 0.1


def main(argv):
  del argv
  import jax
  from agents import runs
  from sdpg_control.experiments import sweep

  results, lines = [], ["| run | settings against the recipe | checkpoint | states x generators | affine share: median "
                        "(min-max) | std: median | mean - CVaR-0.1: median |", "|---|---|---|---|---|---|---|"]
  for workdir in FLAGS.workdirs:
    try:
      saved, builder, env, spec, learner, checkpoint = load_run(workdir, FLAGS.seed)
      if builder.name != "sdpg":
        raise ValueError(f"{workdir!r} is a {builder.name} run; this script reads SDPG runs (a generator critic)")
    except (ValueError, runs.RunFolderError) as e:
      print(f"error: {e}", file=sys.stderr)
      sys.exit(2)
    experiment = saved["experiment"]
    policy = jax.jit(builder.make_policy(spec, evaluation=True))
    params, critic_params = learner.get_variables(["policy", "critic"])
    o, a, _ = visited(env, policy, params, 1, experiment["action_repeat"])
    networks = builder.networks(spec)
    q = noise_grid(FLAGS.levels, networks.noise_dim, FLAGS.seed).astype(np.float32)
    critic = jax.jit(networks.critic_apply)
    rows = []
    for step in np.linspace(0, len(o) - 1, FLAGS.states).astype(int):
      z = np.asarray(critic(critic_params, o[step:step + 1], a[step:step + 1], q[None]))[0]
      rows += generator_rows(step, q, z, builder.config.num_critics, ALPHA)
    share = np.array([r["affine_share"] for r in rows])
    gap = np.array([r["mean"] - r["cvar"] for r in rows])
    name, settings = os.path.basename(os.path.normpath(workdir)), config_changes(workdir)
    results.append({"run": name, "settings": settings, "checkpoint": checkpoint, "task": experiment["task"], "rows": rows,
                    "affine_share_median": float(np.median(share)), "gap_median": float(np.median(gap))})
    lines.append(f"| {name} | {settings or 'recipe'} | {os.path.basename(checkpoint)} | {len(rows)} | {np.median(share):.3f} "
                 f"({share.min():.3f}-{share.max():.3f}) | {np.median([r['std'] for r in rows]):.2f} | "
                 f"{np.median(gap):.2f} |")
    print(lines[-1], flush=True)
  if FLAGS.out:
    sweep.write_result(FLAGS.out, {"command": "python " + " ".join(sys.argv), "levels": FLAGS.levels,
                                   "seed": FLAGS.seed, "runs": results}, "\n".join(lines) + "\n")


if __name__ == "__main__":
  app.run(main)
