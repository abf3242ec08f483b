"""What the actor's objective looks like at the hold on ``point_mass_cliff``: mean and CVaR of the discounted
return-to-go of a mass held at x, for the task's rule or candidate ones.

  python benchmarks/cliff_objective.py --out=benchmarks/results/cliff_objective.json
  python benchmarks/cliff_objective.py --rules=0.015:-15,0.01:-40 --out=benchmarks/results/cliff_objective.json

``cliff_scripted.py`` scores whole episodes from the start; this scores the states of the hold, where the actor
decides where to stay: a critic of a policy that holds at x values those states by this return-to-go
(``cliff_stats.held_return_to_go``: the episode's 500 control steps in agent steps of ``--action_repeat``, 0.99 per
agent step; the recipe's repeat by default, 1 since 2026-12-22, 2 for the results made before). If the
CVaR's curve over x is flat around its best hold, compared with the errors of a learned critic's tail, a CVaR actor
has nothing to follow there. Printed per rule: mean and CVaR-``--level`` per hold, the best hold of each, and how
much the tail gains from the mean's best hold to its own.
"""

from absl import app, flags
import cliff_stats  # noqa: E402  (the benchmarks folder is on sys.path when run as a script)
from sdpg_control.experiments.config import PRESETS

FLAGS = flags.FLAGS
EPISODE_STEPS = 500   # point_mass_cliff's control steps per episode
flags.DEFINE_list("holds", ["0.1", "0.12", "0.15", "0.18", "0.21", "0.24", "0.27"], "Positions x the mass holds.")
flags.DEFINE_list("rules", [], "Rules p0:c (e.g. 0.01:-40); empty: the task's own.")
flags.DEFINE_float("level", 0.1, "CVaR level.")
flags.DEFINE_integer("samples", 20_000, "Sampled returns per hold.")
flags.DEFINE_integer("action_repeat", None, "Control steps per agent step (default: the recipe's, 1; the results "
                     "made before 2026-12-22 used 2). The discount 0.99 is per agent step, as the agents apply it.",
                     lower_bound=1)
flags.DEFINE_string("out", "", "Write the table as JSON here (and the markdown beside it).")


def markdown(table, level, action_repeat: int) -> str:
  holds = list(next(iter(table.values())))
  lines = ["| rule p0:c | " + " | ".join(f"x = {x}" for x in holds) + " | best mean | best CVaR | CVaR gain |",
           "|---|" + "---|" * (len(holds) + 3)]
  for rule, rows in table.items():
    best_mean = max(rows, key=lambda x: rows[x]["mean"])
    best_cvar = max(rows, key=lambda x: rows[x]["cvar"])
    cells = [f"{rows[x]['mean']:.1f} / {rows[x]['cvar']:.1f}" for x in holds]
    lines.append(f"| {rule} | " + " | ".join(cells) + f" | {best_mean} | {best_cvar} | "
                 f"{rows[best_cvar]['cvar'] - rows[best_mean]['cvar']:+.1f} |")
  return ("Cells: mean / CVaR-" + f"{level:g}" + " of the discounted return-to-go of a mass held at x (0.99 per agent "
          f"step, action repeat {action_repeat}, {EPISODE_STEPS // action_repeat} agent steps). CVaR gain: the tail's "
          "best hold against the mean's best, in the same units.\n\n" + "\n".join(lines) + "\n")


def main(argv):
  del argv
  try:
    rules = cliff_stats.band_rules(FLAGS.rules)
  except ValueError as e:
    raise app.UsageError(f"--rules: {e}")
  holds = [float(x) for x in FLAGS.holds]
  repeat = FLAGS.action_repeat or PRESETS["control"]["action_repeat"]
  if EPISODE_STEPS % repeat:
    raise app.UsageError(f"--action_repeat={repeat}: must divide the episode's {EPISODE_STEPS} control steps")
  table = cliff_stats.hold_objective_table(holds, rules, FLAGS.level, samples=FLAGS.samples,
                                           agent_steps=EPISODE_STEPS // repeat, action_repeat=repeat)
  command = (f"python benchmarks/cliff_objective.py --holds={','.join(FLAGS.holds)} --level={FLAGS.level:g} "
             f"--samples={FLAGS.samples} --action_repeat={repeat}"
             + (f" --rules={','.join(FLAGS.rules)}" if FLAGS.rules else ""))
  text = markdown(table, FLAGS.level, repeat)
  print(text)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out, {"command": command, "level": FLAGS.level, "samples": FLAGS.samples,
                                   "action_repeat": repeat, "rules": table}, f"Command: `{command}`\n\n" + text)


if __name__ == "__main__":
  app.run(main)
