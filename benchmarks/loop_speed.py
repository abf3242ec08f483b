"""End-to-end training speed on walker_walk: env steps/s (frames/s) of the single-process driver, with the time split
into environment, acting, learner updates and everything else.

  python benchmarks/loop_speed.py --out=benchmarks/results/loop_speed.json
  python benchmarks/loop_speed.py --preset=control --updates_per_frame=1 --updates_per_call=1,auto
  python benchmarks/loop_speed.py --preset=control --updates_per_frame=1 --risks=cvar0.1,cvar:0.05..1 --rounds=3

``--risks`` measures each agent at each actor risk spec (a range, e.g. ``cvar:0.05..1``, is issue 17's conditioned
actor: the level rides in the observation and every replay batch is relabelled with fresh levels), alternating
within each of ``--rounds`` rounds so that the specs see the same machine load.

``--preset=paper`` (the default): 400-300, batch 256, 51 samples / atoms, no action repeat; ``--preset=control``:
the recipe (256-256 LayerNorm, no action repeat since 2026-12-22; ``--action_repeat=2`` is the repeat its earlier
results had). At each replay ratio (updates per frame; 0.125 is Acme's
samples_per_insert = 32 at batch 256 and no repeat) and each K (``--updates_per_call``: updates per jitted call;
auto = the updates due at each update time: 1 per agent step at the recipe, 2 at action repeat 2). Each measurement warms up for ``--warmup`` frames
(learning starts at 1000 transitions, and the first updates compile), then times ``--steps`` more frames of
``Experiment.run`` (no evaluation, no checkpoint in the window). "acting" includes the n-step adder; "other" is
the wall time not spent in the environment, acting or updates: the loop itself, the episode logging, the rate
limiter, the progress bookkeeping.
"""
import csv
import dataclasses
import itertools
import json
import os
import platform
import tempfile
import time

from absl import app, flags
import numpy as np

FLAGS = flags.FLAGS
flags.DEFINE_list("agents", ["sdpg", "d4pg"], "Agents.")
flags.DEFINE_list("updates_per_frame", ["1.0", "0.125"], "Replay ratios (updates per frame).")
flags.DEFINE_enum("preset", "paper", ["paper", "control"], "The agents' and the experiment's preset: paper (400-300, "
                  "no action repeat) or control (the recipe: 256-256 LayerNorm, no action repeat).")
flags.DEFINE_integer("action_repeat", None, "Frames each action is held for (default: the preset's, 1 for both).")
flags.DEFINE_list("updates_per_call", ["auto"], "K values to measure (auto: the updates due at each update time).")
flags.DEFINE_integer("update_period", 1, "P: the due updates run every P agent steps (1: after every step).")
flags.DEFINE_integer("warmup", 2000, "Env steps before the timed window (learning starts at 1000).")
flags.DEFINE_integer("steps", 2000, "Env steps in the timed window (whole 1000-step episodes).")
flags.DEFINE_string("task", "walker_walk", "Task.")
flags.DEFINE_string("config", "", "Agent config overrides, as launch/run.py --config (e.g. policy_delay=2).")
flags.DEFINE_list("risks", ["neutral"], "Actor risk specs to measure (a range: the conditioned actor).")
flags.DEFINE_integer("rounds", 1, "Rounds; every (ratio, K, agent, risk) is measured once per round, in order.")
flags.DEFINE_string("out", "", "Write the results as JSON here.")


def measure(agent: str, updates_per_frame: float, updates_per_call, risk_spec: str = "neutral") -> dict:
  import agents
  from sdpg_control.experiments import Experiment, ExperimentConfig
  from sdpg_control.experiments.config import PRESETS, override_config
  config = ExperimentConfig(task=FLAGS.task, agent=agent, risk=risk_spec, seed=0, num_steps=FLAGS.warmup,
                            eval_every=10 ** 9,
                            eval_episodes=1, updates_per_frame=updates_per_frame,
                            action_repeat=(FLAGS.action_repeat if FLAGS.action_repeat is not None
                                           else PRESETS[FLAGS.preset]["action_repeat"]),
                            checkpoint_every=10 ** 9,
                            learner_log_every=10 ** 9, updates_per_call=updates_per_call,
                            update_period=FLAGS.update_period)
  with tempfile.TemporaryDirectory() as workdir:
    builder = agents.make_builder(agent, override_config(agents.PRESETS[agent][FLAGS.preset], FLAGS.config))
    experiment = Experiment(config, builder, workdir, progress=False)
    experiment._evaluate = lambda scheduled: ({}, None)  # no evaluation episodes in a throughput run
    experiment._finish = lambda: {}                # nor the final evaluation and checkpoint
    experiment.run()
    experiment.config = dataclasses.replace(config, num_steps=FLAGS.warmup + FLAGS.steps)
    start = time.perf_counter()
    experiment.run()
    wall = time.perf_counter() - start
    experiment._logs["train"].close()
    with open(os.path.join(workdir, "train.csv"), newline="") as f:
      rows = [r for r in csv.DictReader(f) if int(r["env_steps"]) > FLAGS.warmup]
  split = {key: sum(float(r[f"{key}_seconds"]) for r in rows) for key in ("env", "actor", "update")}
  steps = sum(int(r["episode_length"]) for r in rows)
  other = wall - sum(split.values())
  return {"agent": agent, "risk": risk_spec, "preset": FLAGS.preset, "config": FLAGS.config,
          "updates_per_frame": updates_per_frame, "action_repeat": config.action_repeat,
          "updates_per_call": config.resolved_updates_per_call, "update_period": FLAGS.update_period,
          "env_steps": steps,
          "updates": experiment.counter.get("learner_steps"), "wall_seconds": wall,
          "env_steps_per_second": steps / wall, "env_seconds": split["env"], "acting_seconds": split["actor"],
          "update_seconds": split["update"], "other_seconds": other, "other_fraction": other / wall}


def risk_time_ratios(results, baseline: str) -> dict:
  """Per (agent, ratio, K, risk != baseline): the wall time per frame relative to ``baseline``'s in the same round,
  one value per round (``baseline`` env steps/s over the risk's)."""
  by_key = {(r["round"], r["agent"], r["updates_per_frame"], r["updates_per_call"], r["risk"]): r for r in results}
  ratios = {}
  for (round_, agent, upf, k, risk_spec), r in sorted(by_key.items()):
    base = by_key.get((round_, agent, upf, k, baseline))
    if risk_spec != baseline and base is not None:
      ratios.setdefault(f"{agent} {risk_spec} at {upf:g} updates/frame, K {k}", []).append(
          base["env_steps_per_second"] / r["env_steps_per_second"])
  return ratios


def main(argv):
  del argv
  import jax
  results = []
  grid = itertools.product(range(FLAGS.rounds), FLAGS.updates_per_frame, FLAGS.updates_per_call, FLAGS.agents,
                           FLAGS.risks)
  for round_, ratio, k, agent, risk_spec in grid:
    r = measure(agent, float(ratio), None if k == "auto" else int(k), risk_spec)
    r["round"] = round_
    results.append(r)
    print(f"round {round_}: {agent} {risk_spec} ({FLAGS.preset}) at {float(ratio):g} updates/frame, K "
          f"{r['updates_per_call']}, P {FLAGS.update_period}: {r['env_steps_per_second']:.1f} env steps/s; "
          f"env {r['env_seconds']:.1f} s, acting {r['acting_seconds']:.1f} s, updates "
          f"{r['update_seconds']:.1f} s, other {r['other_seconds']:.2f} s ({100 * r['other_fraction']:.1f}%) of "
          f"{r['wall_seconds']:.1f} s", flush=True)
  ratios = risk_time_ratios(results, FLAGS.risks[0])
  for key, values in ratios.items():
    print(f"{key}: training time / {FLAGS.risks[0]}'s, median {np.median(values):.3f} over rounds "
          f"({', '.join(f'{v:.3f}' for v in values)})")
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.atomic_write(FLAGS.out, json.dumps({"results": results, "time_ratios_to_first_risk": {
                                                  key: {"median": float(np.median(v)), "rounds": v}
                                                  for key, v in ratios.items()},
                                              "task": FLAGS.task, "warmup": FLAGS.warmup, "steps": FLAGS.steps,
                                              "machine": f"{platform.machine()}, {os.cpu_count()} CPUs",
                                              "jax": jax.__version__, "date": time.strftime("%Y-%m-%d")}, indent=2))


if __name__ == "__main__":
  app.run(main)
