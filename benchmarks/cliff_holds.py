"""Where learned point-mass policies hold on ``point_mass_cliff``: how near the wall, and how many slips it costs.

  python benchmarks/cliff_holds.py --workdirs=runs/risk_tradeoff_cliff/point_mass_cliff_d4pg_neutral_seed0,\
runs/risk_tradeoff_cliff/point_mass_cliff_d4pg_cvar0.1_seed0 --episodes=50 --out=benchmarks/results/cliff_holds.json

Each run folder's latest policy (deterministic, each action held for the run's action repeat) runs ``--episodes``
seeded episodes; per run: mean and CVaR-0.1 of the return, slips per episode, control steps beyond x = 0.10 (where
slips can happen), and the mean x over each episode's second half (where it holds) with its spread within an
episode. Set against ``benchmarks/results/cliff_scripted.md`` (holding at 0.24 has the best mean, at 0.15 the best
CVaR-0.1), it says whether a risk-averse actor holds further from the wall than a neutral one.
"""
import json
import os
import sys

from absl import app, flags

FLAGS = flags.FLAGS
flags.DEFINE_list("workdirs", [], "Run folders of launch/run.py trained on point_mass_cliff (a fixed risk level).")
flags.DEFINE_integer("episodes", 50, "Episodes per run.")
flags.DEFINE_integer("seed", 4321, "Seed of the start states and the slip draws.")
flags.DEFINE_string("out", "", "Write the summary here as JSON (and a .md table beside it).")

TASK = "point_mass_cliff"
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixed_level_run import open_fixed_level_run  # noqa: E402
from risky_path_stats import hold_stats, holds_markdown, rollout, summarise_holds  # noqa: E402


def main(argv):
  del argv
  import jax
  from agents import runs
  from sdpg_control.experiments import sweep

  rows = []
  for workdir in FLAGS.workdirs:
    try:
      run = open_fixed_level_run(workdir, FLAGS.seed)
      if run.task != TASK:
        raise ValueError(f"{workdir!r} was trained on {run.task!r}; this script reads {TASK!r} runs only")
    except (ValueError, runs.RunFolderError) as e:   # an unknown task is a ValueError too
      print(f"error: {e}", file=sys.stderr)
      sys.exit(2)
    policy = jax.jit(run.builder.make_policy(run.spec, evaluation=True))
    params = run.learner.get_variables(["policy"])[0]
    repeat = run.saved["experiment"]["action_repeat"]
    episodes = []
    for _ in range(FLAGS.episodes):
      positions, rewards, hazard = rollout(run.env, policy, params, repeat)
      episodes.append(hold_stats(positions, rewards, hazard, run.env.task.penalty))
    rows.append({"run": os.path.basename(os.path.normpath(workdir)), "checkpoint": run.checkpoint,
                 **summarise_holds(episodes)})
    print(holds_markdown(rows[-1:]).splitlines()[-1], flush=True)
  text = holds_markdown(rows)
  print(text)
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    summary = {"command": "python " + " ".join(sys.argv), "episodes": FLAGS.episodes, "seed": FLAGS.seed,
               "rows": rows}
    sweep.atomic_write(FLAGS.out, json.dumps(summary, indent=2))
    sweep.atomic_write(os.path.splitext(FLAGS.out)[0] + ".md", text)


if __name__ == "__main__":
  app.run(main)
