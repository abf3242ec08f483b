"""Learner updates per second of SDPG and D4PG, side by side in one process, and their ratio.

  python benchmarks/learner_speed.py --batch_sizes=256,1024 --updates=100 --repeats=3 --out=benchmarks/results/learner_speed_1.json

Both agents use their default widths (400/300), n = 51 samples / 51 atoms, on walker_walk's spec (24-dim
observation, 6-dim action) and random batches. Each measurement times ``--updates`` jitted updates after a warm-up;
the agents alternate within every repeat so both see the same machine load, and the median over repeats is reported.
"""
import dataclasses
import json
import os
import platform
import time

from absl import app, flags

import jax
import numpy as np

import agents
import risk
from agents.d4pg import D4PGBuilder
from agents.sdpg import SDPGBuilder
from dm_env import specs as dm_specs
from sdpg_control import specs, types
from sdpg_control.experiments import sweep

FLAGS = flags.FLAGS
flags.DEFINE_list("batch_sizes", ["256"], "Batch sizes to measure.")
flags.DEFINE_integer("updates", 200, "Timed updates per measurement.")
flags.DEFINE_integer("repeats", 3, "Repeats (the median is reported).")
flags.DEFINE_string("risk", "neutral", "Actor risk measure of both agents.")
flags.DEFINE_string("out", "", "Write the results as JSON here.")



def paper_config(agent: str, batch_size: int):
  """The agent's paper preset (400-300 networks) at ``batch_size`` (the warm-up raised to at least one batch)."""
  return dataclasses.replace(agents.PRESETS[agent]["paper"], batch_size=batch_size,
                             min_replay_size=max(1000, batch_size))

def walker_spec(obs_dim=24, act_dim=6):
  return specs.EnvironmentSpec(
      observations=dm_specs.Array((obs_dim,), np.float32),
      actions=dm_specs.BoundedArray((act_dim,), np.float32, -1.0, 1.0),
      rewards=dm_specs.Array((), np.float32), discounts=dm_specs.BoundedArray((), np.float32, 0.0, 1.0))


def random_batch(spec, batch_size, seed=0):
  rng = np.random.default_rng(seed)
  return types.Transition(
      observation=rng.normal(size=(batch_size, spec.obs_dim)).astype(np.float32),
      action=rng.uniform(-1, 1, size=(batch_size, spec.act_dim)).astype(np.float32),
      reward=rng.uniform(0, 5, size=(batch_size,)).astype(np.float32),
      discount=np.full((batch_size,), 0.99 ** 5, np.float32),
      next_observation=rng.normal(size=(batch_size, spec.obs_dim)).astype(np.float32))


def make_timer(builder, spec, batch_size, measure):
  batch = jax.device_put(random_batch(spec, batch_size))
  learner = builder.make_learner(spec, measure, seed=0, sample=lambda: batch)
  for _ in range(5):  # compile and warm up
    metrics = learner.step()
  jax.block_until_ready(metrics)

  def timed(num_updates):
    start = time.perf_counter()
    for _ in range(num_updates):
      metrics = learner.step()
    jax.block_until_ready((metrics, learner.state))
    return num_updates / (time.perf_counter() - start)

  return timed


def main(argv):
  del argv
  spec = walker_spec()
  measure = risk.parse(FLAGS.risk)
  results = {"jax": jax.__version__, "device": str(jax.devices()[0]), "platform": platform.platform(),
             "processor": platform.processor(), "cpu_count": os.cpu_count(), "updates": FLAGS.updates,
             "repeats": FLAGS.repeats, "risk": FLAGS.risk, "date": time.strftime("%Y-%m-%d"), "runs": []}
  for batch_size in [int(b) for b in FLAGS.batch_sizes]:
    sdpg = make_timer(SDPGBuilder(paper_config("sdpg", batch_size)), spec, batch_size, measure)
    d4pg = make_timer(D4PGBuilder(paper_config("d4pg", batch_size)), spec, batch_size, measure)
    rows = []
    for r in range(FLAGS.repeats):
      d, s = d4pg(FLAGS.updates), sdpg(FLAGS.updates)
      rows.append({"d4pg_updates_per_s": d, "sdpg_updates_per_s": s, "time_ratio_sdpg_over_d4pg": d / s})
      print(f"batch {batch_size} repeat {r}: D4PG {d:7.1f} upd/s  SDPG {s:7.1f} upd/s  "
            f"SDPG/D4PG time {d / s:.3f}", flush=True)
    med = {k: float(np.median([row[k] for row in rows])) for k in rows[0]}
    print(f"batch {batch_size} median: D4PG {med['d4pg_updates_per_s']:.1f} upd/s, SDPG "
          f"{med['sdpg_updates_per_s']:.1f} upd/s, SDPG step time = {med['time_ratio_sdpg_over_d4pg']:.3f} x D4PG")
    results["runs"].append({"batch_size": batch_size, "repeats": rows, "median": med})
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps(results, indent=2))


if __name__ == "__main__":
  app.run(main)
