"""SDPG learner updates per second at several chunk sizes of the per-sample head, beside D4PG, in one process.

  python benchmarks/sdpg_head_chunk.py --chunks=2,4,8,16,32,256 --out=benchmarks/results/sdpg_head_chunk.json
  python benchmarks/sdpg_head_chunk.py --preset=control --config=num_critics=2 --chunks=4,8,16,32   # the recipe, twin
  python benchmarks/sdpg_head_chunk.py --preset=control --chunks=8,16 --unrolls=1,4,all   # loop iterations too

``agents.sdpg.networks.generator_head`` evaluates its [chunk, n, H] per-sample tensors over chunks of
``HEAD_CHUNK`` transitions, ``HEAD_UNROLL`` chunks per iteration of their loop; a chunk of the whole batch (256) is
the unchunked head. Each setting is compiled with its chunk size and unroll, then all settings and D4PG are timed in
turn within every repeat (same machine load); medians are reported. Widths, batch and spec as ``learner_speed.py``
(``--preset=paper``, 400-300), or the recipe's (``--preset=control``), with ``--config`` overrides for SDPG
(``launch/run.py --config``).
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
from agents.sdpg import networks as sdpg_networks
from sdpg_control.experiments import config as experiment_config
from sdpg_control.experiments import sweep
from learner_speed import make_timer, walker_spec  # this folder is on sys.path when run as a script

FLAGS = flags.FLAGS
flags.DEFINE_list("chunks", ["2", "4", "8", "16", "32", "256"], "HEAD_CHUNK values to measure.")
flags.DEFINE_list("unrolls", ["1"], "HEAD_UNROLL values to measure with every chunk size ('all': the loop written "
                  "out).")
flags.DEFINE_integer("batch_size", 256, "Batch size.")
flags.DEFINE_enum("preset", "paper", ["paper", "control"], "Both agents' preset: paper (400-300) or the recipe.")
flags.DEFINE_string("config", "", "SDPG config overrides, as launch/run.py --config.")
# --updates, --repeats and --out are learner_speed's flags (defined when it is imported).


def main(argv):
  del argv
  spec, measure, batch_size = walker_spec(), risk.parse("neutral"), FLAGS.batch_size
  default_chunk, default_unroll = sdpg_networks.HEAD_CHUNK, sdpg_networks.HEAD_UNROLL
  def config(agent):
    base = dataclasses.replace(agents.PRESETS[agent][FLAGS.preset], batch_size=batch_size,
                               min_replay_size=max(1000, batch_size))
    return experiment_config.override_config(base, FLAGS.config) if agent == "sdpg" else base

  timers = {"d4pg": make_timer(D4PGBuilder(config("d4pg")), spec, batch_size, measure)}
  try:
    for chunk in [int(c) for c in FLAGS.chunks]:
      for unroll in FLAGS.unrolls:
        # both are read when the update is traced, which make_timer's warm-up does
        sdpg_networks.HEAD_CHUNK = chunk
        sdpg_networks.HEAD_UNROLL = True if unroll == "all" else int(unroll)
        name = f"sdpg_chunk{chunk}" + ("" if FLAGS.unrolls == ["1"] else f"_unroll{unroll}")
        timers[name] = make_timer(SDPGBuilder(config("sdpg")), spec, batch_size, measure)
  finally:
    sdpg_networks.HEAD_CHUNK, sdpg_networks.HEAD_UNROLL = default_chunk, default_unroll
  rows = {name: [] for name in timers}
  for r in range(FLAGS.repeats):
    for name, timed in timers.items():
      rows[name].append(1e3 / timed(FLAGS.updates))
    print(f"repeat {r}: " + "  ".join(f"{k} {v[-1]:.2f} ms" for k, v in rows.items()), flush=True)
  median = {name: float(np.median(v)) for name, v in rows.items()}
  d4pg = median["d4pg"]
  for name, ms in median.items():
    print(f"{name:16s} {ms:7.2f} ms per update   {ms / d4pg:.3f} x D4PG")
  if FLAGS.out:
    results = {"jax": jax.__version__, "device": str(jax.devices()[0]), "platform": platform.platform(),
               "cpu_count": os.cpu_count(), "preset": FLAGS.preset, "config": FLAGS.config, "batch_size": batch_size, "updates": FLAGS.updates,
               "repeats": FLAGS.repeats, "date": time.strftime("%Y-%m-%d"), "default_chunk": default_chunk,
               "default_unroll": default_unroll,
               "ms_per_update": rows, "median_ms_per_update": median,
               "median_time_ratio_over_d4pg": {k: v / d4pg for k, v in median.items()}}
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps(results, indent=2))


if __name__ == "__main__":
  app.run(main)
