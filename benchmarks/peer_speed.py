"""Training throughput against the JAX peer, side by side: SBX TD3 and DDPG against our SDPG and D4PG.

  bash benchmarks/peer_setup.sh          # the peer in .peer-venv/ (git-ignored)
  .venv/bin/python benchmarks/peer_speed.py --rounds=3 --out=benchmarks/results/peer_speed.json

Each round runs, one after the other in alternating order (even rounds forward, odd rounds reversed), SBX TD3,
SBX DDPG (``benchmarks/peer_speed_sbx.py`` in the peer's environment) and our SDPG and D4PG
(``benchmarks/loop_speed.py`` at the paper preset: 400-300, batch 256, 1 update per env step, learning after 1000,
no action repeat) on the same task, each a fresh process timing ``--steps`` env steps after ``--warmup``. Written:
the JSON (every measurement) and a Markdown table beside it (median and range over rounds of each agent's env
steps/s and of each ratio ours / peer). Run it on a quiet machine: nothing else may run meanwhile.
"""
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from absl import app, flags

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLAGS = flags.FLAGS
flags.DEFINE_integer("rounds", 3, "Alternating rounds.")
flags.DEFINE_integer("warmup", 2000, "Env steps before the timed window.")
flags.DEFINE_integer("steps", 2000, "Timed env steps.")
flags.DEFINE_string("task", "walker_walk", "Task.")
flags.DEFINE_string("peer_python", os.path.join(ROOT, ".peer-venv", "bin", "python"), "The peer's interpreter.")
flags.DEFINE_string("out", "benchmarks/results/peer_speed.json", "JSON output (a .md table is written beside it).")

AGENTS = ("sbx_td3", "sbx_ddpg", "sdpg", "d4pg")


def measure(agent: str) -> float:
  """Env steps/s of one fresh run of ``agent``."""
  if agent.startswith("sbx_"):
    command = [FLAGS.peer_python, os.path.join(ROOT, "benchmarks", "peer_speed_sbx.py"), f"--algo={agent[4:]}",
               f"--task={FLAGS.task}", f"--warmup={FLAGS.warmup}", f"--steps={FLAGS.steps}"]
    result = subprocess.run(command, capture_output=True, text=True, check=True)
    return float(json.loads(result.stdout.strip().splitlines()[-1])["env_steps_per_second"])
  with tempfile.TemporaryDirectory() as tmp:
    out = os.path.join(tmp, "loop.json")
    command = [sys.executable, os.path.join(ROOT, "benchmarks", "loop_speed.py"), f"--agents={agent}",
               "--updates_per_step=1.0", f"--warmup={FLAGS.warmup}", f"--steps={FLAGS.steps}", f"--task={FLAGS.task}",
               f"--out={out}"]
    subprocess.run(command, capture_output=True, text=True, check=True)
    with open(out) as f:
      return float(json.load(f)["results"][0]["env_steps_per_second"])


def summary(measurements: list[dict]) -> dict:
  """Median and range over rounds of each agent's speed and of each ours / peer ratio (ratios within a round)."""
  by_round: dict = {}
  for m in measurements:
    by_round.setdefault(m["round"], {})[m["agent"]] = m["env_steps_per_second"]
  out = {}
  for agent in AGENTS:
    values = [r[agent] for r in by_round.values() if agent in r]
    if values:
      out[agent] = {"median": float(np.median(values)), "min": float(min(values)), "max": float(max(values))}
  for ours in ("sdpg", "d4pg"):
    for peer in ("sbx_td3", "sbx_ddpg"):
      ratios = [r[ours] / r[peer] for r in by_round.values() if ours in r and peer in r]
      if ratios:
        out[f"{ours}/{peer}"] = {"median": float(np.median(ratios)), "min": float(min(ratios)),
                                 "max": float(max(ratios))}
  return out


def markdown(table: dict) -> str:
  lines = ["| what | median | range |", "|---|---|---|"]
  for name, s in table.items():
    unit = "x" if "/" in name else " env steps/s"
    lines.append(f"| {name} | {s['median']:.2f}{unit} | {s['min']:.2f} - {s['max']:.2f} |")
  return "\n".join(lines) + "\n"


def main(argv):
  del argv
  from sdpg_control.experiments import sweep
  if not os.path.exists(FLAGS.peer_python):
    raise app.UsageError(f"no peer at {FLAGS.peer_python}: run bash benchmarks/peer_setup.sh first")
  measurements = []
  for k in range(FLAGS.rounds):
    order = AGENTS if k % 2 == 0 else tuple(reversed(AGENTS))
    for agent in order:
      speed = measure(agent)
      measurements.append({"round": k, "agent": agent, "env_steps_per_second": speed})
      print(f"round {k}: {agent} {speed:.1f} env steps/s", flush=True)
  table = summary(measurements)
  result = {"task": FLAGS.task, "warmup": FLAGS.warmup, "steps": FLAGS.steps, "rounds": FLAGS.rounds,
            "date": time.strftime("%Y-%m-%d"), "measurements": measurements, "summary": table}
  sweep.atomic_write(FLAGS.out, json.dumps(result, indent=2))
  sweep.atomic_write(os.path.splitext(FLAGS.out)[0] + ".md", markdown(table))
  print(markdown(table))


if __name__ == "__main__":
  app.run(main)
