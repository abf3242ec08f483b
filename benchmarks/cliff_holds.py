"""Where learned point-mass policies hold on ``point_mass_cliff`` (or ``point_mass_cliff_steep``): how near the wall, how many slips it costs, and
which way the critic's risk measure asks the actor to move there.

  python benchmarks/cliff_holds.py --workdirs=runs/risk_tradeoff_cliff/point_mass_cliff_d4pg_neutral_seed0,\
runs/risk_tradeoff_cliff/point_mass_cliff_d4pg_cvar0.1_seed0 --episodes=50 --out=benchmarks/results/cliff_holds.json

Each run folder's latest policy (deterministic, each action held for the run's action repeat) runs ``--episodes``
seeded episodes; per run: mean and CVaR-0.1 of the return, slips per episode, control steps beyond x = 0.10 (where
slips can happen), and the mean x over each episode's second half (where it holds) with its spread within an
episode. Set against ``benchmarks/results/cliff_scripted.md`` (holding at 0.24 has the best mean, at 0.15 the best
CVaR-0.1), it says whether a risk-averse actor holds further from the wall than a neutral one.

A run conditioned on the risk level (``--risk=cvar:0.05..1``) is evaluated at each of ``--levels``, one row per level.
With ``--slopes`` each row also has the critic's answer at the states of the hold (the agent steps of each episode's
second half): the x action there, and the slope of the critic's measure (the row's level) and of its mean in the x
action (``risky_path_stats.action_slopes``: central differences of 0.05); a negative measure slope is the critic
asking the actor to step back from the wall. For a conditioned run the row also gives the x action and the measure's
slope at the hold states of the highest level (the same states for every row: does the level alone change them?).
"""
import os
import sys

from absl import app, flags
import numpy as np

FLAGS = flags.FLAGS
flags.DEFINE_list("workdirs", [], "Run folders of launch/run.py trained on point_mass_cliff or "
                  "point_mass_cliff_steep (a fixed level or a range).")
flags.DEFINE_integer("episodes", 50, "Episodes per run.")
flags.DEFINE_integer("seed", 4321, "Seed of the start states and the slip draws.")
flags.DEFINE_list("levels", ["0.1", "0.25", "1"], "Levels at which a conditioned run is evaluated.")
flags.DEFINE_bool("slopes", True, "Also report the critic's slopes in the x action at the hold states.")
flags.DEFINE_list("gap_offsets", [], "Also report the critic's gap mean - CVaR-0.1 at the hold states with the x "
                  "action moved by each of these offsets (e.g. -0.3,-0.15,0,0.15,0.3; "
                  "risky_path_stats.tail_gap_profile); empty: not reported.")
flags.DEFINE_string("out", "", "Write the summary here as JSON (and a .md table beside it).")

TASKS = ("point_mass_cliff", "point_mass_cliff_steep")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixed_level_run import open_run  # noqa: E402
from risky_path_stats import (action_slopes, hold_stats, holds_markdown, rollout,  # noqa: E402
                              summarise_holds, tail_gap_profile)


def late(observations):
  """The agent steps of an episode's second half [T', O]."""
  return np.asarray(observations[len(observations) // 2:])


def run_level(run, policy, params, critic_params, level):
  """Episodes of ``run``'s policy at ``level`` (None: a fixed-level run): (the row's numbers, the hold states)."""
  from sdpg_control import conditioning
  env = run.env if level is None else conditioning.LevelObservation(run.env, run.measure, level=level)
  repeat = run.saved["experiment"]["action_repeat"]
  episodes, states = [], []
  for _ in range(FLAGS.episodes):
    observations = []
    positions, rewards, hazard = rollout(env, policy, params, repeat, inner=run.env, observations=observations)
    episodes.append(hold_stats(positions, rewards, hazard, run.env.task.penalty))
    states.append(late(observations))
  row = summarise_holds(episodes)
  states = np.concatenate(states)
  if FLAGS.slopes:
    measure = run.measure if level is None else run.measure.measure(level)
    row.update(slopes_at(run, policy, params, critic_params, states, measure, "own"))
  return row, states


def slopes_at(run, policy, params, critic_params, states, measure, where):
  """The x action and the slopes of ``measure`` and of the mean at ``states`` [B, O] (``where`` names them)."""
  import jax
  import risk
  actions = np.asarray(jax.vmap(lambda o: policy(params, jax.random.PRNGKey(0), o))(states))
  distribution_at = lambda o, a: run.builder.return_distribution(run.spec, critic_params, o, a, seed=0)
  slopes = action_slopes(distribution_at, states, actions, {"measure": measure, "mean": risk.parse("neutral")})
  row = {f"action_x_{where}": float(actions[:, 0].mean()), f"slope_measure_{where}": slopes["measure"],
         f"slope_mean_{where}": slopes["mean"]}
  if FLAGS.gap_offsets and where == "own":
    profile = tail_gap_profile(distribution_at, states, actions, [float(v) for v in FLAGS.gap_offsets])
    row["tail_gap_by_offset"] = {f"{k:+g}": v for k, v in profile.items()}
  return row


def main(argv):
  del argv
  import jax
  from agents import runs
  from sdpg_control import conditioning
  from sdpg_control.experiments import sweep

  rows = []
  for workdir in FLAGS.workdirs:
    try:
      run = open_run(workdir, FLAGS.seed)
      if run.task not in TASKS:
        raise ValueError(f"{workdir!r} was trained on {run.task!r}; this script reads runs of {' or '.join(TASKS)}")
      conditioned = conditioning.is_conditioned(run.measure)
      levels = [float(x) for x in FLAGS.levels] if conditioned else [None]
      for level in levels:
        if level is not None:
          run.measure.measure(level)   # outside the range: a ValueError naming it
    except (ValueError, runs.RunFolderError) as e:   # an unknown task is a ValueError too
      print(f"error: {e}", file=sys.stderr)
      sys.exit(2)
    policy = jax.jit(run.builder.make_policy(run.spec, evaluation=True))
    params, critic_params = run.learner.get_variables(["policy", "critic"])
    name = os.path.basename(os.path.normpath(workdir))
    results = [(level, *run_level(run, policy, params, critic_params, level)) for level in levels]
    reference = results[-1][2] if conditioned else None   # the hold states of the highest level given
    for level, row, _ in results:
      label = name if level is None else f"{name} @ {level:g}"
      row = {"run": label, "checkpoint": run.checkpoint, "level": level, **row}
      if conditioned and FLAGS.slopes:
        states = reference.copy()
        states[:, -1] = conditioning.feature(run.measure, level)
        row.update(slopes_at(run, policy, params, critic_params, states, run.measure.measure(level), "reference"))
      rows.append(row)
      print(holds_markdown(rows[-1:]).splitlines()[-1], flush=True)
  text = holds_markdown(rows)
  if any("tail_gap_by_offset" in row for row in rows):
    offsets = list(next(r for r in rows if "tail_gap_by_offset" in r)["tail_gap_by_offset"])
    text += ("\nThe critic's mean - CVaR-0.1 at the hold states, the x action moved by each offset:\n\n| run | "
             + " | ".join(offsets) + " |\n|" + "---|" * (len(offsets) + 1) + "\n")
    text += "".join(f"| {r['run']} | " + " | ".join(f"{r['tail_gap_by_offset'][k]:.2f}" for k in offsets) + " |\n"
                    for r in rows if "tail_gap_by_offset" in r)
  print(text)
  if FLAGS.out:
    summary = {"command": "python " + " ".join(sys.argv), "episodes": FLAGS.episodes, "seed": FLAGS.seed,
               "rows": rows}
    sweep.write_result(FLAGS.out, summary, text)


if __name__ == "__main__":
  app.run(main)
