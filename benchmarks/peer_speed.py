"""Training throughput against the JAX peer, side by side: SBX TD3 and DDPG against our SDPG and D4PG.

  bash benchmarks/peer_setup.sh          # the peer in .peer-venv/ (git-ignored)
  .venv/bin/python benchmarks/peer_speed.py --rounds=3 --out=benchmarks/results/peer_speed.json
  .venv/bin/python benchmarks/peer_speed.py --setting=recipe --agents=sbx_td3,sdpg,d4pg --out=benchmarks/results/peer_speed_recipe.json

Each round runs, one after the other in alternating order (even rounds forward, odd rounds reversed), SBX TD3,
SBX DDPG (``benchmarks/peer_speed_sbx.py`` in the peer's environment) and our agents (``benchmarks/loop_speed.py``)
on the same task, widths, batch, replay ratio (1 update per frame) and warm-up (learning after 1000 transitions),
each a fresh process timing ``--steps`` frames after ``--warmup``. ``--setting=paper``: 400-300, no action repeat
(our paper preset); ``recipe``: 256-256 (our control preset; SBX with the same widths). ``--action_repeat``
(default: the preset's, 1 for both since 2026-12-22; the earlier recipe JSONs are at 2) holds each action k frames on
both sides, SBX with k gradient steps per agent step (1 update per frame either way). Written: the JSON (every measurement) and a Markdown table beside it (median and
range over rounds of each agent's frames/s and of each ratio ours / peer; then each agent's milliseconds per frame
inside its updates and outside them, :func:`time_split`). ``--cpu=N`` pins every measured process
to core N (as the learning sweeps run: one process per core), without it XLA's pool spans every core. Run it on a
quiet machine: nothing else may run meanwhile.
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
flags.DEFINE_enum("setting", "paper", ["paper", "recipe"], "paper: 400-300, no action repeat (our paper preset); "
                  "recipe: 256-256 (our control preset, SBX with the same widths).")
flags.DEFINE_integer("action_repeat", None, "Frames each action is held for, both sides (default: the preset's, 1; "
                     "the recipe's JSONs before 2026-12-22 are at 2).")
flags.DEFINE_integer("cpu", None, "Pin every measured process, ours and the peer's, to this core (as the learning "
                     "sweeps run, one process per core); default: not pinned (XLA's pool over every core).")
flags.DEFINE_list("agents", ["sbx_td3", "sbx_ddpg", "sdpg", "d4pg", "sdpg_p2", "d4pg_p2"], "What to measure.")

# Ours: agent -> extra loop_speed flags. Plain: the defaults (the updates due at each update time in one jitted call:
# 1 at both presets, 2 at action repeat 2). "_k1": one call per update (before fused updates). "_p2": the due updates
# every 2 agent steps, 2 per call (SB3's train_freq=2, gradient_steps=2; a schedule change, same replay ratio).
# "_d2": TD3's policy delay 2 (the actor and the targets at every second update; an algorithm option).
# "sdpg_first": SDPG's actor on its first generator only (TD3's first-critic actor; an algorithm option), and
# "sdpg_first_d2" with the policy delay as well. "d4pg_relu_d2": D4PG as close to TD3's update as it gets (plain ReLU
# torsos, the delayed actor; its categorical critic and single critic stay), to separate the network from the head.
# Any agent, ours or the peer's, + "_t1": the same process with XLA's single-thread flag (sweep.SINGLE_THREAD_ENV, as
# the learning sweeps set it). jax 0.10 does not honour it (sdpg_control/experiments/cores.py: only the CPU affinity
# bounds a process), so "_t1" runs XLA's default pool too; kept so that the earlier results can be rerun.
OURS = {"sdpg": [], "d4pg": [], "sdpg_k1": ["--updates_per_call=1"], "d4pg_k1": ["--updates_per_call=1"],
        "sdpg_p2": ["--update_period=2"], "d4pg_p2": ["--update_period=2"],
        "sdpg_d2": ["--config=policy_delay=2"], "d4pg_d2": ["--config=policy_delay=2"],
        "sdpg_first": ["--config=actor_generators=first"],
        "sdpg_first_d2": ["--config=actor_generators=first,policy_delay=2"],
        "d4pg_relu_d2": ["--config=network=mlp,policy_delay=2"]}


def action_repeat() -> int:
  """``--action_repeat``, or the preset's (``--setting=paper``: the paper preset; ``recipe``: the control preset)."""
  from sdpg_control.experiments.config import PRESETS
  if FLAGS.action_repeat is not None:
    if FLAGS.action_repeat < 1:
      raise app.UsageError(f"--action_repeat must be >= 1, got {FLAGS.action_repeat}")
    return FLAGS.action_repeat
  return PRESETS["paper" if FLAGS.setting == "paper" else "control"]["action_repeat"]


def known(agent: str) -> bool:
  base = agent.removesuffix("_t1")
  return base in OURS or base in ("sbx_td3", "sbx_ddpg")


def environment(agent: str) -> dict:
  """The process environment of one measurement: ours and the peer's alike, one XLA thread for a "_t1" agent."""
  from sdpg_control.experiments import sweep
  env = dict(os.environ)
  if agent.endswith("_t1"):
    env["XLA_FLAGS"] = " ".join(filter(None, [env.get("XLA_FLAGS", ""), sweep.SINGLE_THREAD_ENV["XLA_FLAGS"]]))
  return env


def measure(agent: str) -> tuple[float, dict]:
  """Env steps/s of one fresh run of ``agent``, and for ours loop_speed's split of the time."""
  from sdpg_control.experiments import cores
  env, agent = environment(agent), agent.removesuffix("_t1")
  if agent.startswith("sbx_"):
    command = [FLAGS.peer_python, os.path.join(ROOT, "benchmarks", "peer_speed_sbx.py"), f"--algo={agent[4:]}",
               f"--task={FLAGS.task}", f"--warmup={FLAGS.warmup}", f"--steps={FLAGS.steps}",
               f"--setting={FLAGS.setting}", f"--action_repeat={action_repeat()}"]
    result = subprocess.run(command, capture_output=True, text=True, check=True, env=env,
                            preexec_fn=cores.preexec(FLAGS.cpu))
    line = json.loads(result.stdout.strip().splitlines()[-1])
    return float(line["env_steps_per_second"]), {key: line[key] for key in ("update_seconds", "wall_seconds", "updates")
                                                 if key in line}
  with tempfile.TemporaryDirectory() as tmp:
    out = os.path.join(tmp, "loop.json")
    preset = "paper" if FLAGS.setting == "paper" else "control"
    command = [sys.executable, os.path.join(ROOT, "benchmarks", "loop_speed.py"), f"--agents={agent.split('_')[0]}",
               "--updates_per_frame=1.0", f"--warmup={FLAGS.warmup}", f"--steps={FLAGS.steps}", f"--task={FLAGS.task}",
               f"--preset={preset}", f"--action_repeat={action_repeat()}", f"--out={out}"] + OURS[agent]
    subprocess.run(command, capture_output=True, text=True, check=True, env=env, preexec_fn=cores.preexec(FLAGS.cpu))
    with open(out) as f:
      loop = json.load(f)["results"][0]
    split = {key: loop[key] for key in ("env_seconds", "acting_seconds", "update_seconds", "other_seconds",
                                        "wall_seconds", "updates", "updates_per_call", "update_period")}
    return float(loop["env_steps_per_second"]), split


def summary(measurements: list[dict]) -> dict:
  """Median and range over rounds of each agent's speed and of each ours / peer ratio (ratios within a round)."""
  by_round: dict = {}
  for m in measurements:
    by_round.setdefault(m["round"], {})[m["agent"]] = m["env_steps_per_second"]
  out = {}
  for agent in FLAGS.agents:
    values = [r[agent] for r in by_round.values() if agent in r]
    if values:
      out[agent] = {"median": float(np.median(values)), "min": float(min(values)), "max": float(max(values))}
  for ours in [a for a in FLAGS.agents if not a.startswith("sbx_")]:
    for peer in [a for a in FLAGS.agents if a.startswith("sbx_")]:
      ratios = [r[ours] / r[peer] for r in by_round.values() if ours in r and peer in r]
      if ratios:
        out[f"{ours}/{peer}"] = {"median": float(np.median(ratios)), "min": float(min(ratios)),
                                 "max": float(max(ratios))}
  return out


def time_split(measurements: list[dict], steps: int) -> dict:
  """Where each agent's frames went: the median over rounds of its milliseconds per timed frame inside its updates
  (ours: the learner's ``step_many``, replay sampling included; SBX: ``model.train``, SB3's sampling included) and
  outside them (the environment, acting, the loop), from the measurements that carry ``update_seconds``."""
  out = {}
  for agent in dict.fromkeys(m["agent"] for m in measurements):
    rows = [m for m in measurements if m["agent"] == agent and "update_seconds" in m]
    if rows:
      out[agent] = {"update_ms_per_frame": float(np.median([1e3 * m["update_seconds"] / steps for m in rows])),
                    "rest_ms_per_frame": float(np.median([1e3 * (m["wall_seconds"] - m["update_seconds"]) / steps
                                                          for m in rows]))}
  return out


def markdown(table: dict, split: dict = None) -> str:
  lines = ["| what | median | range |", "|---|---|---|"]
  for name, s in table.items():
    unit = "x" if "/" in name else " env steps/s"
    lines.append(f"| {name} | {s['median']:.2f}{unit} | {s['min']:.2f} - {s['max']:.2f} |")
  if split:
    lines += ["", "| agent | ms per frame in updates | ms per frame outside them |", "|---|---|---|"]
    lines += [f"| {agent} | {s['update_ms_per_frame']:.2f} | {s['rest_ms_per_frame']:.2f} |"
              for agent, s in split.items()]
  return "\n".join(lines) + "\n"


def main(argv):
  del argv
  unknown = [a for a in FLAGS.agents if not known(a)]
  if unknown:
    raise app.UsageError(f"--agents: unknown {unknown}; allowed: sbx_td3, sbx_ddpg, {', '.join(OURS)}, each "
                         "optionally with _t1 (one XLA thread)")
  from sdpg_control.experiments import cores, sweep
  if FLAGS.cpu is not None and FLAGS.cpu not in cores.available_cores():
    raise app.UsageError(f"--cpu={FLAGS.cpu}: not a core this process may use; allowed: "
                         f"{', '.join(map(str, cores.available_cores()))}")
  if not os.path.exists(FLAGS.peer_python):
    raise app.UsageError(f"no peer at {FLAGS.peer_python}: run bash benchmarks/peer_setup.sh first")
  measurements = []
  for k in range(FLAGS.rounds):
    order = FLAGS.agents if k % 2 == 0 else list(reversed(FLAGS.agents))
    for agent in order:
      speed, split = measure(agent)
      measurements.append({"round": k, "agent": agent, "env_steps_per_second": speed, **split})
      print(f"round {k}: {agent} {speed:.1f} env steps/s", flush=True)
  table, split = summary(measurements), time_split(measurements, FLAGS.steps)
  result = {"task": FLAGS.task, "setting": FLAGS.setting, "action_repeat": action_repeat(), "warmup": FLAGS.warmup,
            "steps": FLAGS.steps, "rounds": FLAGS.rounds, "cpu": FLAGS.cpu, "date": time.strftime("%Y-%m-%d"),
            "measurements": measurements, "summary": table, "time_split": split}
  sweep.write_result(FLAGS.out, result, markdown(table, split))
  print(markdown(table, split))


if __name__ == "__main__":
  app.run(main)
