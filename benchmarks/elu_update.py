"""The update's time with the torsos' ELU as ``exp(x) - 1`` (sdpg_control.networks.mlp.elu) against jax.nn.elu.

  python benchmarks/elu_update.py --out=benchmarks/results/elu_update.json

Both agents at the recipe (``control``: Acme's LayerNorm MLP, whose layers after the first are ELU), batch 256,
walker_walk's spec; the two variants alternate, ``--repeats`` rounds of ``--updates`` updates each, in one process
(``learner_speed.make_timer``). Run it on a quiet machine.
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
from sdpg_control.experiments import sweep
from sdpg_control.networks import mlp

import learner_speed  # noqa: E402  (the benchmarks folder is on sys.path when run as a script)

FLAGS = flags.FLAGS
flags.DEFINE_list("agents", ["d4pg", "sdpg"], "Agents.")
# --updates, --repeats, --batch_sizes and --out are learner_speed's flags; the first batch size is used.

VARIANTS = {"exp_minus_1": mlp.elu, "jax_nn_elu": jax.nn.elu}


def main(argv):
  del argv
  spec, measure, batch_size = learner_speed.walker_spec(), risk.parse("neutral"), int(FLAGS.batch_sizes[0])
  results = {"jax": jax.__version__, "platform": platform.platform(), "xla_flags": os.environ.get("XLA_FLAGS", ""),
             "batch_size": batch_size, "date": time.strftime("%Y-%m-%d"), "rows": []}
  for agent in FLAGS.agents:
    builder = agents.make_builder(agent, dataclasses.replace(agents.PRESETS[agent]["control"], batch_size=batch_size))
    timers = {}
    for name, fn in VARIANTS.items():
      mlp.elu = fn  # LayerNormMLP looks the function up when the update is traced: in make_timer's warm-up
      timers[name] = learner_speed.make_timer(builder, spec, batch_size, measure)
    mlp.elu = VARIANTS["exp_minus_1"]
    rates = {name: [] for name in VARIANTS}
    for _ in range(FLAGS.repeats):
      for name, timed in timers.items():
        rates[name].append(timed(FLAGS.updates))
    row = {"agent": agent, **{f"{name}_ms": 1e3 / float(np.median(r)) for name, r in rates.items()}}
    row["ratio_jax_over_exp"] = row["jax_nn_elu_ms"] / row["exp_minus_1_ms"]
    results["rows"].append(row)
    print(f"{agent}: exp(x) - 1 {row['exp_minus_1_ms']:.2f} ms, jax.nn.elu {row['jax_nn_elu_ms']:.2f} ms per update "
          f"(jax.nn.elu / exp = {row['ratio_jax_over_exp']:.3f})", flush=True)
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps(results, indent=2))


if __name__ == "__main__":
  app.run(main)
