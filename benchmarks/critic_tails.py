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
import glob
import json
import os

from absl import app, flags

FLAGS = flags.FLAGS
flags.DEFINE_list("workdirs", [], "Run folders, or glob patterns of run folders, each with evaluation/report.json.")
flags.DEFINE_string("out", "", "Write the table as JSON here (and the markdown beside it).")


def tail_row(workdir: str) -> dict:
  """One run's row: the critic's mean and CVaR-0.1 at the start states against Monte-Carlo's, and their errors."""
  path = os.path.join(workdir, "evaluation", "report.json")
  try:
    with open(path) as f:
      report = json.load(f)
    critic = report["critic"]
    row = {"run": os.path.basename(os.path.normpath(workdir)), "agent": report["agent"], "risk": report["risk"],
           "atoms": critic.get("atoms"), "samples_per_state": critic.get("samples_per_state"),
           "predicted_mean": float(critic["predicted_mean"]),
           "monte_carlo_mean": float(critic["monte_carlo_bootstrapped_mean"]),
           "predicted_cvar": float(critic["predicted_cvar0.1"]),
           "predicted_pooled_cvar": float(critic.get("predicted_pooled_cvar0.1", float("nan"))),
           "monte_carlo_cvar": float(critic["monte_carlo_bootstrapped_cvar0.1"])}
  except (OSError, ValueError, KeyError, TypeError) as e:
    raise ValueError(f"{path}: not an evaluation report with the critic's CVaR-0.1 ({type(e).__name__}: {e})") from None
  pooled = row["predicted_pooled_cvar"]
  row["pooled"] = pooled == pooled   # False: only the per-state mean is in the report (an upper bound, above)
  row["cvar_error"] = (pooled if row["pooled"] else row["predicted_cvar"]) - row["monte_carlo_cvar"]
  row["mean_error"] = row["predicted_mean"] - row["monte_carlo_mean"]
  return row


def expand(patterns) -> list:
  """Run folders from folders and glob patterns, sorted, each once; ValueError naming a pattern that matches none."""
  found = []
  for pattern in patterns:
    matches = sorted(p for p in glob.glob(pattern) if os.path.isdir(p))
    if not matches:
      raise ValueError(f"--workdirs: {pattern!r} matches no run folder")
    found.extend(m for m in matches if m not in found)
  return found


def markdown(rows) -> str:
  lines = ["| run | atoms / samples per state | critic mean | Monte-Carlo mean | critic CVaR-0.1 (pooled) | Monte-Carlo CVaR-0.1 | "
           "CVaR-0.1 error | mean error |", "|---|---|---|---|---|---|---|---|"]
  for r in rows:
    pooled = f"{r['predicted_pooled_cvar']:.2f}" if r["pooled"] else f"<= {r['predicted_cvar']:.2f}"
    error = f"{r['cvar_error']:+.2f}" if r["pooled"] else f"<= {r['cvar_error']:+.2f}"
    size = f"{r['atoms']} atoms" if r["atoms"] else f"{r['samples_per_state']} samples"
    lines.append(f"| {r['run']} | {size} | {r['predicted_mean']:.2f} | {r['monte_carlo_mean']:.2f} | {pooled} | "
                 f"{r['monte_carlo_cvar']:.2f} | {error} | {r['mean_error']:+.2f} |")
  return "\n".join(lines) + ("\n\n(start states of the evaluation episodes; Monte-Carlo: the discounted returns "
                             "with the critic's value past the time limit added; `<=`: the report has only the mean "
                             "over states of each state's CVaR, an upper bound of the pooled one)\n")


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
    os.makedirs(os.path.dirname(os.path.abspath(FLAGS.out)), exist_ok=True)
    for path, content in ((FLAGS.out, json.dumps(rows, indent=1)), (os.path.splitext(FLAGS.out)[0] + ".md", text)):
      with open(path + ".tmp", "w") as f:
        f.write(content)
      os.replace(path + ".tmp", path)


if __name__ == "__main__":
  app.run(main)
