"""How far from this CPU's limit each agent's update runs: the update's FLOPs against measured matmul throughput.

  python benchmarks/update_bound.py --out=benchmarks/results/update_bound.json

For each agent and preset (``paper``: 400-300 ReLU; ``control``: the recipe's 256-256 LayerNorm), batch 256, on
walker_walk's spec: the FLOPs of one jitted update as XLA counts them (``compiled.cost_analysis()``, after fusion),
the update's measured time (median of ``--repeats`` x ``--updates`` updates on a fixed batch, as
``learner_speed.py``), and this machine's float32 matmul throughput measured in the same process: a large square
matmul (the practical peak) and the update's own biggest layer shape ([256, 256] x [256, 256] for the recipe,
[256, 400] x [400, 300] for the paper). The bound is FLOPs / peak; the update's distance to it is time / bound. Run
it on a quiet machine.
"""
import dataclasses
import json
import os
import platform
import time

from absl import app, flags

import jax
import jax.numpy as jnp
import numpy as np

import agents
import risk
from sdpg_control.experiments import sweep

import learner_speed  # noqa: E402  (the benchmarks folder is on sys.path when run as a script)

FLAGS = flags.FLAGS
flags.DEFINE_list("agents", ["sdpg", "d4pg"], "Agents.")
flags.DEFINE_list("presets", ["control", "paper"], "Presets.")
flags.DEFINE_integer("batch_size", 256, "Batch size.")
# --updates, --repeats and --out are learner_speed's flags.

LAYER_SHAPES = {"control": (256, 256, 256), "paper": (256, 400, 300)}


def matmul_gflops(m: int, k: int, n: int, seconds: float = 1.0) -> float:
  """Measured float32 GFLOP/s of an [m, k] x [k, n] jitted matmul (2 m k n FLOPs per call), over ~``seconds``."""
  rng = np.random.default_rng(0)
  a = jnp.asarray(rng.standard_normal((m, k), dtype=np.float32))
  b = jnp.asarray(rng.standard_normal((k, n), dtype=np.float32))
  f = jax.jit(lambda a, b: a @ b)
  f(a, b).block_until_ready()
  calls, start = 0, time.perf_counter()
  while time.perf_counter() - start < seconds:
    out = f(a, b)
    calls += 1
  out.block_until_ready()
  return 2.0 * m * k * n * calls / (time.perf_counter() - start) / 1e9


def update_flops(learner, batch) -> float:
  """FLOPs of one update as XLA's cost analysis counts them."""
  compiled = learner._update.lower(learner.state, batch).compile()
  cost = compiled.cost_analysis()
  cost = cost[0] if isinstance(cost, (list, tuple)) else cost
  return float(cost["flops"])


def main(argv):
  del argv
  spec = learner_speed.walker_spec()
  measure = risk.parse("neutral")
  peak = max(matmul_gflops(1024, 1024, 1024) for _ in range(3))
  results = {"jax": jax.__version__, "platform": platform.platform(), "cpu_count": os.cpu_count(),
             "xla_flags": os.environ.get("XLA_FLAGS", ""), "batch_size": FLAGS.batch_size,
             "date": time.strftime("%Y-%m-%d"), "peak_matmul_gflops": peak, "rows": []}
  print(f"peak float32 matmul (1024^3): {peak:.1f} GFLOP/s")
  for preset in FLAGS.presets:
    m, k, n = LAYER_SHAPES[preset]
    layer = max(matmul_gflops(m, k, n) for _ in range(3))
    for agent in FLAGS.agents:
      builder = agents.make_builder(agent, dataclasses.replace(
          agents.PRESETS[agent][preset], batch_size=FLAGS.batch_size, min_replay_size=max(1000, FLAGS.batch_size)))
      batch = jax.device_put(learner_speed.random_batch(spec, FLAGS.batch_size))
      learner = builder.make_learner(spec, measure, 0, lambda: batch)
      flops = update_flops(learner, learner._sample())   # SDPG's sample adds its generator noise
      timed = learner_speed.make_timer(builder, spec, FLAGS.batch_size, measure)
      per_second = float(np.median([timed(FLAGS.updates) for _ in range(FLAGS.repeats)]))
      seconds = 1.0 / per_second
      row = {"agent": agent, "preset": preset, "update_gflop": flops / 1e9, "update_ms": 1e3 * seconds,
             "achieved_gflops": flops / seconds / 1e9, "layer_matmul_gflops": layer,
             "bound_ms_at_peak": 1e3 * flops / (peak * 1e9), "bound_ms_at_layer_speed": 1e3 * flops / (layer * 1e9)}
      row["times_the_peak_bound"] = row["update_ms"] / row["bound_ms_at_peak"]
      row["times_the_layer_bound"] = row["update_ms"] / row["bound_ms_at_layer_speed"]
      results["rows"].append(row)
      print(f"{agent} {preset}: {row['update_gflop']:.3f} GFLOP/update, {row['update_ms']:.2f} ms "
            f"({row['achieved_gflops']:.1f} GFLOP/s); bound {row['bound_ms_at_peak']:.2f} ms at the peak "
            f"({row['times_the_peak_bound']:.1f}x), {row['bound_ms_at_layer_speed']:.2f} ms at the layer's "
            f"matmul speed {layer:.1f} GFLOP/s ({row['times_the_layer_bound']:.1f}x)", flush=True)
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps(results, indent=2))


if __name__ == "__main__":
  app.run(main)
