"""A code change's effect on the recipe update's time: an earlier commit against the working tree, alternating.

  python benchmarks/code_ab.py --before=HEAD~1 --agents=d4pg,sdpg --rounds=3 --cpu=1 \
      --out=benchmarks/results/weight_gradient_ab.json

Checks ``--before`` out into a temporary git worktree and, round by round, runs ``benchmarks/option_update.py
--variants='recipe:'`` for each agent from that worktree (``PYTHONPATH`` on it) and from this checkout, one fresh
process each, pinned to ``--cpu`` with one XLA thread, as the learning runs are. Reports each side's ms per update
per round and the after / before ratios (their median and range). Run it on a quiet machine (pause training runs).
"""
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

from absl import app, flags

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from sdpg_control.experiments import sweep  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_string("before", "HEAD", "The commit (any git revision) whose update is the baseline.")
flags.DEFINE_list("agents", ["d4pg", "sdpg"], "Agents whose recipe update is timed.")
flags.DEFINE_integer("rounds", 3, "Alternating rounds (each: every agent, before then after).")
flags.DEFINE_integer("updates", 100, "Updates per repeat (option_update.py's --updates).")
flags.DEFINE_integer("repeats", 3, "Repeats per process (option_update.py's --repeats), their median reported.")
flags.DEFINE_integer("cpu", 1, "Core every timed process is pinned to.")
flags.DEFINE_string("what", "", "A sentence for the JSON: what the change is.")
flags.DEFINE_string("out", "", "JSON output.")


def time_update(tree: str, agent: str, out: str) -> float:
  """ms per recipe update of ``agent`` as the code in ``tree`` computes it (one pinned process)."""
  env = dict(os.environ, PYTHONPATH=tree, XLA_FLAGS="--xla_cpu_multi_thread_eigen=false", JAX_PLATFORMS="cpu")
  cmd = ["taskset", "-c", str(FLAGS.cpu), sys.executable, os.path.join(tree, "benchmarks", "option_update.py"),
         f"--agent={agent}", "--variants=recipe:", f"--updates={FLAGS.updates}", f"--repeats={FLAGS.repeats}",
         f"--out={out}"]
  subprocess.run(cmd, cwd=tree, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
  with open(out) as f:
    return json.load(f)["rows"][0]["ms_per_update"]


def main(argv):
  del argv
  work = tempfile.mkdtemp(prefix="code_ab_")
  before_tree = os.path.join(work, "before")
  commit = subprocess.run(["git", "rev-parse", FLAGS.before], cwd=ROOT, check=True, capture_output=True,
                          text=True).stdout.strip()
  subprocess.run(["git", "worktree", "add", "--detach", "-f", before_tree, commit], cwd=ROOT, check=True,
                 capture_output=True)
  try:
    rounds = []
    for r in range(FLAGS.rounds):
      row = {}
      for agent in FLAGS.agents:
        b = time_update(before_tree, agent, os.path.join(work, f"{agent}_before_{r}.json"))
        a = time_update(ROOT, agent, os.path.join(work, f"{agent}_after_{r}.json"))
        row[agent] = {"before_ms": b, "after_ms": a, "ratio": a / b}
        print(f"round {r + 1} {agent}: before {b:.2f} ms, after {a:.2f} ms per update ({a / b:.3f}x)", flush=True)
      rounds.append(row)
  finally:
    subprocess.run(["git", "worktree", "remove", "--force", before_tree], cwd=ROOT, capture_output=True)
  summary = {}
  for agent in FLAGS.agents:
    ratios = [row[agent]["ratio"] for row in rounds]
    summary[agent] = {"before_ms_median": float(np.median([row[agent]["before_ms"] for row in rounds])),
                      "after_ms_median": float(np.median([row[agent]["after_ms"] for row in rounds])),
                      "ratio_median": float(np.median(ratios)), "ratio_min": min(ratios), "ratio_max": max(ratios)}
    s = summary[agent]
    print(f"{agent}: {s['before_ms_median']:.2f} -> {s['after_ms_median']:.2f} ms per update (medians); ratio "
          f"median {s['ratio_median']:.3f}, range {s['ratio_min']:.3f}-{s['ratio_max']:.3f}")
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps(
        {"what": FLAGS.what, "before": commit, "after": "working tree of " + subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip(),
         "cpu": FLAGS.cpu, "updates": FLAGS.updates, "repeats": FLAGS.repeats, "platform": platform.platform(),
         "date": time.strftime("%Y-%m-%d"), "rounds": rounds, "summary": summary}, indent=2))


if __name__ == "__main__":
  app.run(main)
