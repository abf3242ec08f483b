"""The critic's CVaR-0.1 at the start states against the Monte-Carlo one, run by run, from evaluation reports.

  python benchmarks/critic_tails.py --workdirs='benchmarks/results/risk_tradeoff_cliff/runs/*cvar0.1*' \
      --out=benchmarks/results/critic_tails_cliff.json

Reads each run's ``evaluation/report.json`` (``launch/evaluate.py``: 100 episodes in the trade-off sweeps) and sets
the critic's prediction at the episodes' start states beside the discounted returns that followed them (with the
critic's value of the rest past the time limit added: ``monte_carlo_bootstrapped_*``). The fair comparison for a
tail is the *pooled* prediction (the equal-weight mixture over the start states, ``predicted_pooled_cvar0.1``), since
the Monte-Carlo returns mix the start states too. Reports written before the pooled view (2026-12-18: the D4PG
cliff sweeps of that day) have only the mean over states of each state's CVaR (``predicted_cvar0.1``), which is at
least the pooled one (a mixture's CVaR is at most the mean of its parts' CVaRs), so ``predicted - Monte-Carlo``
there bounds the pooled error from above.
"""
from absl import app, flags
from critic_tail_stats import expand, markdown, tail_row  # noqa: E402  (benchmarks/ is on sys.path as a script)

from sdpg_control.experiments import sweep

FLAGS = flags.FLAGS
flags.DEFINE_list("workdirs", [], "Run folders, or glob patterns of run folders, each with evaluation/report.json.")
flags.DEFINE_string("out", "", "Write the table as JSON here (and the markdown beside it).")


def main(argv):
  del argv
  try:
    rows = [tail_row(w) for w in expand(FLAGS.workdirs)]
  except ValueError as e:
    raise app.UsageError(str(e))
  if not rows:
    raise app.UsageError("--workdirs: no run folders given")
  text = markdown(rows)
  print(text)
  if FLAGS.out:
    sweep.write_result(FLAGS.out, rows, text, indent=1)


if __name__ == "__main__":
  app.run(main)
