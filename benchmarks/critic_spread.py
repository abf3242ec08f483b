"""How wide each run's critic believes the return is, at the end of training, from its ``learner.csv``.

  python benchmarks/critic_spread.py --workdirs='benchmarks/results/risk_tradeoff_steep_sdpg/runs/*' \
      --out=benchmarks/results/risk_tradeoff_steep_sdpg/spread.md

Per run, averaged over the last ``--last`` logged rows (each row is one update's replay batch): ``z_std``, the
critic's per-state spread (SDPG: the std of each state's generated samples, averaged over the batch; D4PG does not
log it), and ``q_mean - q_risk``, the gap between the critic's mean and the actor's risk measure at the policy's
action (0 for a neutral actor). A risk-averse actor whose critic's spread stays far below its neutral twin's has
no tail to act on: its measure's gradient is nearly its mean's (why the spread stays small is a separate question;
``cliff_holds.py --gap_offsets`` checks whether it is local to the policy's action).
"""
import glob
import os
import sys

from absl import app, flags

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from critic_spread_stats import spread_markdown, spread_row  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_list("workdirs", [], "Run folders (globs allowed), each with a learner.csv.")
flags.DEFINE_integer("last", 5, "Average over this many last rows of learner.csv.")
flags.DEFINE_string("out", "", "Also write the table here (markdown).")


def main(argv):
  del argv
  folders = sorted(f for pattern in FLAGS.workdirs for f in glob.glob(pattern)
                   if os.path.exists(os.path.join(f, "learner.csv")))
  if not folders:
    raise app.UsageError(f"--workdirs={','.join(FLAGS.workdirs)}: no run folder with a learner.csv")
  if FLAGS.last < 1:
    raise app.UsageError(f"--last={FLAGS.last}: must be at least 1")
  rows = [spread_row(folder, FLAGS.last) for folder in folders]
  text = (f"Command: `python benchmarks/critic_spread.py --workdirs={','.join(FLAGS.workdirs)} --last={FLAGS.last}`\n\n"
          + spread_markdown(rows))
  print(text)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.atomic_write(FLAGS.out, text)


if __name__ == "__main__":
  app.run(main)
