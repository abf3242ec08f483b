"""The trade-off that ``point_mass_cliff`` offers, measured with scripted policies that hold the mass at a fixed x.

  python benchmarks/cliff_scripted.py --out=benchmarks/results/cliff_scripted.json
  python benchmarks/cliff_scripted.py --rules=0.015:-15,0.02:-10 --out=benchmarks/results/cliff_rules.json

The task (``sdpg_control.envs.risky``): the reward grows with x up to 1 at x = 0.28, and beyond x = 0.10 each control
step's reward is replaced by ``c`` with probability ``p0 ((x - 0.10) / 0.18)^2``. A policy ``hold x*`` drives the mass
from its start to x* (a PD law on x, another holding y at 0) and holds it there. The nearer the wall it holds, the
more reward per step and the more slips, so the mean return peaks at some x* and the lower tail prefers a smaller
one: the trade-off is continuous, a local policy gradient can follow it, and the hazard is met at every step of the
hold, not once per episode. Each policy's trajectories are recorded once with the slip off (the draw never moves the
mass and is not observed), and each rule ``p0:c`` draws its slips on the recorded positions, ``--draws`` times per
episode. Printed per rule: for each x*, mean and CVaR-0.1 of the episode return, of the discounted return (0.995 per
control step: the recipe's 0.99 per agent step at action repeat 2) and slips per episode, and which x* is best for the
mean and which for the CVaR-0.1.
"""

from absl import app, flags
import cliff_stats  # noqa: E402  (the benchmarks folder is on sys.path when run as a script)

FLAGS = flags.FLAGS
flags.DEFINE_list("holds", ["0.12", "0.15", "0.18", "0.21", "0.24", "0.27"], "Positions x* the policies hold.")
flags.DEFINE_list("rules", [], "Rules p0:c (e.g. 0.02:-10); empty: the task's own.")
flags.DEFINE_integer("episodes", 100, "Recorded episodes per policy.")
flags.DEFINE_integer("draws", 20, "Slip draws per recorded episode.")
flags.DEFINE_float("discount", 0.995, "Discount per control step of the discounted return.")
flags.DEFINE_string("out", "", "Write the table as JSON here (and the markdown beside it).")


def main(argv):
  del argv
  try:
    rules = cliff_stats.band_rules(FLAGS.rules)
  except ValueError as e:
    raise app.UsageError(f"--rules: {e}")
  holds = [float(x) for x in FLAGS.holds]
  table = cliff_stats.rules_table(holds, rules, FLAGS.episodes, FLAGS.discount, FLAGS.draws)
  command = (f"python benchmarks/cliff_scripted.py --holds={','.join(FLAGS.holds)} --episodes={FLAGS.episodes} "
             f"--draws={FLAGS.draws}" + (f" --rules={','.join(FLAGS.rules)}" if FLAGS.rules else ""))
  text = cliff_stats.markdown(table)
  print(text)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out, {"command": command, "episodes": FLAGS.episodes, "draws": FLAGS.draws,
                                   "discount": FLAGS.discount, "rules": table},
                       f"Command: `{command}` (point_mass_cliff; best x* per rule in bold; discounted at "
                       f"{FLAGS.discount} per control step; mean / CVaR-0.1 / slips per episode below)\n\n" + text)


if __name__ == "__main__":
  app.run(main)
