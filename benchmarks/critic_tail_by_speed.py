"""Does a speed-penalty runner's critic see the penalty where the runner is fast? Its tail by speed, run by run.

  python benchmarks/critic_tail_by_speed.py \
      --workdirs=runs/risk_tradeoff_graded_ar1_200k/cheetah_run_graded_sdpg_cvar0.1_seed0 --episodes=5 \
      --out=benchmarks/results/risk_tradeoff_graded_ar1_200k/critic_tail_by_speed.json

For each run (a ``cheetah_run_graded`` / ``cheetah_run_risky`` / ``walker_run_risky`` run folder: its latest
checkpoint) the evaluation policy runs ``--episodes`` episodes of the plain task (the penalty's draw neither moves
the physics nor is observed, so the states are the risky task's); at every agent step the critic's return
distribution at (o, pi(o)) gives its mean and CVaR-0.1, grouped by the forward speed of the step's last frame
(``critic_tail_stats.visited_with_speed`` and ``tail_by_bin``). A critic that models the penalty has a gap (mean - CVaR-0.1) that grows with
the speed where the penalty's probability grows; for a runner holding one speed the discounted gap is 0 below the
rule's ``v_max`` and, for ``cheetah_run_graded`` at discount 0.99, 11.7 at 3 m/s and 55.1 at 4 m/s
(``benchmarks/results/speed_penalty_model_graded.md``: 28.69 - 16.95 = 11.7 at 3 m/s; 28.40 - (-26.68) = 55.1 at 4).
"""
import os
import sys

from absl import app, flags

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from critic_tail_stats import load_run, tail_by_bin, visited_with_speed  # noqa: E402
from risky_path_stats import measure_of  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_list("workdirs", [], "Run folders of a speed-penalty task.")
flags.DEFINE_integer("episodes", 5, "Episodes of the evaluation policy per run.")
flags.DEFINE_list("edges", ["0", "1", "2", "2.5", "3", "3.5", "4", "4.5", "5", "6", "8"], "Speed bins' edges (m/s).")
flags.DEFINE_integer("seed", 0, "Seed of the start states and of the critic's noise.")
flags.DEFINE_string("out", "", "Write the rows as JSON here (and a .md beside it).")

PLAIN = {"cheetah_run_graded": "cheetah_run", "cheetah_run_risky": "cheetah_run", "walker_run_risky": "walker_run"}


def main(argv):
  del argv
  import jax
  import risk
  from agents import runs
  from sdpg_control.experiments import sweep

  edges = [float(e) for e in FLAGS.edges]
  cvar, neutral = risk.parse("cvar0.1"), risk.parse("neutral")
  results, lines = [], []
  for workdir in FLAGS.workdirs:
    try:
      saved, builder, env, spec, learner, checkpoint = load_run(workdir, FLAGS.seed, PLAIN)
    except (ValueError, runs.RunFolderError) as e:
      print(f"error: {e}", file=sys.stderr)
      sys.exit(2)
    policy = jax.jit(builder.make_policy(spec, evaluation=True))
    params, critic_params = learner.get_variables(["policy", "critic"])
    o, a, speed = visited_with_speed(env, policy, params, FLAGS.episodes, saved["experiment"]["action_repeat"])
    distribution = builder.return_distribution(spec, critic_params, o, a, seed=FLAGS.seed)
    rows = tail_by_bin(speed, measure_of(distribution, neutral), measure_of(distribution, cvar), edges)
    name = os.path.basename(os.path.normpath(workdir))
    results.append({"run": name, "checkpoint": checkpoint, "states": len(speed), "bins": rows})
    lines += [f"{name} ({len(speed)} states, {FLAGS.episodes} episodes):", "",
              "| speed (m/s) | states | critic mean | critic CVaR-0.1 | gap |", "|---|---|---|---|---|"]
    lines += [f"| {r['low']:g}-{r['high']:g} | {r['states']} | {r['mean']:.2f} | {r['risk']:.2f} | {r['gap']:.2f} |"
              for r in rows] + [""]
    print("\n".join(lines[-len(rows) - 5:]), flush=True)
  if FLAGS.out:
    sweep.write_result(FLAGS.out, {"command": "python " + " ".join(sys.argv), "episodes": FLAGS.episodes,
                                   "seed": FLAGS.seed, "runs": results}, "\n".join(lines))


if __name__ == "__main__":
  app.run(main)
