"""How much of a categorical critic's tail at the start states is the projection along the way, nothing random.

  python benchmarks/categorical_chain.py --out=benchmarks/results/categorical_chain.json
  python benchmarks/categorical_chain.py --workdirs='runs/risk_tradeoff_steep_ar1/*d4pg*' \
      --out=benchmarks/results/risk_tradeoff_steep_ar1/categorical_chain.json

``categorical_tail.py`` measures the artefact of a state whose reward is the same at every step (at most one atom
spacing). A start state is different: its value is a discounted copy of states further on, and each n-step target
``R + gamma^n z`` shrinks the next state's atoms off the grid, which rlax's L2 projection spreads back onto two
atoms each. Along a chain of deterministic states this spread adds up from the goal back to the start: the mean is
kept, the lower tail is not. ``critic_tail_stats.approach`` computes every state's projected distribution backwards
along such a chain (one projection per state, the goal's own fixed point at the end).

First table: ``--approach_steps`` zero-reward steps before a goal held forever at ``--goal_value`` (100: reward 1
per step at discount 0.99), for each support. Second (``--workdirs``, D4PG runs): each run's own policy is rolled
out for ``--episodes`` seeded episodes, the slip-free ones (no reward equal to the task's penalty) give the mean
reward of each control step, and that sequence, followed by its last ``--tail_steps`` steps' mean reward held forever
(the critic bootstraps through the time limit), is the chain, on the run's own support, n-step and discount. Its
start state's CVaR-0.1 is what the projection alone leaves of a return with no slip in it; the run's report
(``evaluation/report.json``) gives the critic's predicted CVaR-0.1 at the start states and Monte-Carlo's.
"""
import os
import sys

from absl import app, flags
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from critic_tail_stats import chain_start, expand, parse_support, slip_free_rewards, tail_row  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_list("supports", ["-150:250:51", "-150:250:101", "-150:250:201", "-150:150:51"],
                  "Supports vmin:vmax:num_atoms for the first table (D4PG's default first).")
flags.DEFINE_list("approach_steps", ["0", "25", "50", "100", "130", "200"],
                  "Zero-reward steps before the goal (first table).")
flags.DEFINE_float("goal_value", 100.0, "Return of the goal, held forever (first table).")
flags.DEFINE_float("discount", 0.99, "Discount per agent step (first table).")
flags.DEFINE_integer("n_step", 3, "n of the n-step target (first table).")
flags.DEFINE_integer("iterations", 3000, "Applications of the projected Bellman operator for the goal's fixed point.")
flags.DEFINE_list("workdirs", [], "D4PG run folders (glob patterns allowed) for the second table.")
flags.DEFINE_integer("episodes", 20, "Episodes of each run's policy (second table).")
flags.DEFINE_integer("tail_steps", 100, "Last control steps whose mean reward is held forever after the episode.")
flags.DEFINE_integer("seed", 4321, "Seed of the start states and the penalty draws.")
flags.DEFINE_string("out", "", "Write both tables as JSON here (and the markdown beside it).")


def run_chain(workdir: str) -> dict:
  """A D4PG run's slip-free mean reward sequence as a chain, on its own support (module docstring)."""
  import jax
  from fixed_level_run import open_fixed_level_run
  from risky_path_stats import rollout

  report = tail_row(workdir)   # first: a run without its evaluation report fails before any rollout
  run = open_fixed_level_run(workdir, FLAGS.seed)
  if run.saved["agent"] != "d4pg":
    raise ValueError(f"{workdir!r} is a {run.saved['agent']} run; the chain is on a categorical critic's support "
                     "(d4pg)")
  penalty = getattr(run.env.task, "penalty", None)
  if penalty is None:
    raise ValueError(f"{workdir!r}: task {run.task!r} has no penalty to leave out")
  config = run.agent_config
  repeat = run.saved["experiment"]["action_repeat"]
  policy = jax.jit(run.builder.make_policy(run.spec, evaluation=True))
  params = run.learner.get_variables(["policy"])[0]
  episodes = [rollout(run.env, policy, params, repeat)[1] for _ in range(FLAGS.episodes)]
  rewards, clean = slip_free_rewards(episodes, penalty, repeat)
  if not clean:
    raise ValueError(f"{workdir!r}: every one of {FLAGS.episodes} episodes has a penalty; raise --episodes")
  goal_value = float(rewards[-FLAGS.tail_steps:].mean()) / (1.0 - config.discount)
  atoms = np.linspace(config.vmin, config.vmax, config.num_atoms)
  row = chain_start(atoms, rewards, goal_value, config.discount, config.n_step, FLAGS.iterations)
  return {"run": os.path.basename(os.path.normpath(workdir)), "risk": report["risk"], "clean_episodes": clean,
          "support": f"{config.vmin:g}:{config.vmax:g}:{config.num_atoms}", "chain_true": row["true"],
          "chain_mean": row["mean"], "chain_cvar": row["cvar"], "predicted_mean": report["predicted_mean"],
          "predicted_cvar": report["predicted_cvar"], "monte_carlo_mean": report["monte_carlo_mean"],
          "monte_carlo_cvar": report["monte_carlo_cvar"]}


def markdown(approach_rows, run_rows) -> str:
  lines = [f"Start state of a chain of zero-reward steps before a goal held at {FLAGS.goal_value:g} "
           f"({FLAGS.n_step}-step targets, discount {FLAGS.discount}): true return / projected mean / projected "
           "CVaR-0.1 (nothing random: the true CVaR-0.1 is the true return)", "",
           "| support | " + " | ".join(f"{k} steps" for k in FLAGS.approach_steps) + " |",
           "|---|" + "---|" * len(FLAGS.approach_steps)]
  for support in FLAGS.supports:
    cells = [f"{r['true']:.1f} / {r['mean']:.1f} / **{r['cvar']:.1f}**" for r in approach_rows
             if r["support"] == support]
    lines.append(f"| {support} | " + " | ".join(cells) + " |")
  if run_rows:
    lines += ["", "Each D4PG run's slip-free mean reward sequence as the chain, on its own support: the chain's "
              "start (true / projected mean / projected CVaR-0.1) against the critic's prediction at the start "
              "states and Monte-Carlo's (mean / CVaR-0.1, `evaluation/report.json`, the return past the time limit "
              "bootstrapped)", "",
              "| run | slip-free episodes | chain: true / mean / CVaR-0.1 | critic: mean / CVaR-0.1 | "
              "Monte-Carlo: mean / CVaR-0.1 |", "|---|---|---|---|---|"]
    for r in run_rows:
      lines.append(f"| {r['run']} | {r['clean_episodes']} | {r['chain_true']:.1f} / {r['chain_mean']:.1f} / "
                   f"**{r['chain_cvar']:.1f}** | {r['predicted_mean']:.1f} / **{r['predicted_cvar']:.1f}** | "
                   f"{r['monte_carlo_mean']:.1f} / {r['monte_carlo_cvar']:.1f} |")
  return "\n".join(lines)


def main(argv):
  del argv
  from agents import runs
  from sdpg_control.experiments import sweep

  try:
    supports = [(text, parse_support(text)) for text in FLAGS.supports]
  except ValueError as e:
    raise app.UsageError(str(e))
  try:
    steps = [int(k) for k in FLAGS.approach_steps]
    if any(k < 0 for k in steps):
      raise ValueError
  except ValueError:
    raise app.UsageError(f"--approach_steps={','.join(FLAGS.approach_steps)}: expected whole numbers of steps >= 0")
  if FLAGS.episodes < 1 or FLAGS.tail_steps < 1:
    raise app.UsageError(f"--episodes={FLAGS.episodes}, --tail_steps={FLAGS.tail_steps}: each must be >= 1")
  approach_rows = [{"support": text, "steps": k,
                    **chain_start(atoms, np.zeros(k), FLAGS.goal_value, FLAGS.discount, FLAGS.n_step,
                                  FLAGS.iterations)}
                   for text, atoms in supports for k in steps]
  try:
    workdirs = expand(FLAGS.workdirs)
  except ValueError as e:
    raise app.UsageError(str(e))
  run_rows = []
  for workdir in workdirs:
    try:
      run_rows.append(run_chain(workdir))
    except (ValueError, runs.RunFolderError) as e:   # a line naming the run, then exit 2 (nothing written)
      print(f"error: {e}", file=sys.stderr)
      sys.exit(2)
    print(f"{run_rows[-1]['run']}: chain CVaR-0.1 {run_rows[-1]['chain_cvar']:.1f}", flush=True)
  text = markdown(approach_rows, run_rows)
  print(text)
  if FLAGS.out:
    settings = {"goal_value": FLAGS.goal_value, "discount": FLAGS.discount, "n_step": FLAGS.n_step,
                "iterations": FLAGS.iterations, "episodes": FLAGS.episodes, "tail_steps": FLAGS.tail_steps,
                "seed": FLAGS.seed}
    sweep.write_result(FLAGS.out, {"settings": settings, "approach": approach_rows, "runs": run_rows}, text + "\n",
                       indent=1)


if __name__ == "__main__":
  app.run(main)
