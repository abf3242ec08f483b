"""Where a learner update's time goes: op time per XLA fusion of one agent's jitted update, from a profiler trace.

  python benchmarks/profile_update.py --agent=sdpg --updates=20 --top=30

Compiles the agent's update at ``--preset`` (paper: widths 400/300; control: the recipe's 256-256; batch 256,
walker_walk's spec, random batches, risk neutral, as ``learner_speed.py``), records ``--updates`` updates with ``jax.profiler`` and sums each op's time per update. Each
op is named with the source operation XLA recorded for it (its ``op_name`` in the optimised HLO, dumped beside the
trace). Ops of a ``while`` loop (the SDPG head's chunks) appear both as the loop and as its body's ops. Times are
summed over threads, so their total exceeds the wall time on more than one core.
"""
import collections
import glob
import gzip
import json
import os
import re
import sys
import tempfile

WORK = tempfile.mkdtemp(prefix="profile_update_")
os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                           f" --xla_dump_to={WORK}/hlo --xla_dump_hlo_as_text --xla_dump_hlo_module_re=.*update.*")

from absl import app, flags  # noqa: E402

import jax  # noqa: E402

import risk  # noqa: E402
from agents.d4pg import D4PGBuilder  # noqa: E402
from agents.sdpg import SDPGBuilder  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from learner_speed import random_batch, walker_spec  # noqa: E402

FLAGS = flags.FLAGS
flags.DEFINE_enum("agent", "sdpg", ["sdpg", "d4pg"], "Agent whose update is profiled.")
flags.DEFINE_integer("top", 25, "Ops to print, by time.")
flags.DEFINE_integer("batch_size", 256, "Batch size.")
flags.DEFINE_enum("preset", "paper", ["paper", "control"], "The agent's preset (paper: 400-300; control: the recipe).")
# --updates (profiled updates after a warm-up) is learner_speed's flag, defined when it is imported.

_NOT_OPS = ("Thunk", "$", "Pjit", "Common", "ParseArguments", "Slinky")


def op_names(hlo_dir: str) -> dict:
  """Op name -> (shape, source op_name) from the optimised HLO text of the update."""
  names = {}
  for path in glob.glob(os.path.join(hlo_dir, "*update*cpu_after_optimizations.txt")):
    for line in open(path):
      m = re.match(r'\s*(?:ROOT )?%?([\w.\-]+) = (\S+) .*?op_name="([^"]+)"', line)
      if m:
        names.setdefault(m.group(1), (m.group(2), m.group(3)))
  return names


def op_times(trace_dir: str, num_updates: int) -> collections.Counter:
  """Op name -> microseconds per update, summed over threads, from the trace's complete events."""
  path = glob.glob(os.path.join(trace_dir, "plugins", "profile", "*", "*.trace.json.gz"))[0]
  totals = collections.Counter()
  for event in json.load(gzip.open(path))["traceEvents"]:
    if event.get("ph") == "X" and not event["name"].startswith(_NOT_OPS):
      totals[event["name"]] += event["dur"] / num_updates
  return totals


def main(argv):
  del argv
  spec, batch_size = walker_spec(), FLAGS.batch_size
  import dataclasses
  import agents
  config = dataclasses.replace(agents.PRESETS[FLAGS.agent][FLAGS.preset], batch_size=batch_size,
                               min_replay_size=max(1000, batch_size))
  builder = SDPGBuilder(config) if FLAGS.agent == "sdpg" else D4PGBuilder(config)
  batch = jax.device_put(random_batch(spec, batch_size))
  learner = builder.make_learner(spec, risk.parse("neutral"), seed=0, sample=lambda: batch)
  for _ in range(5):
    metrics = learner.step()
  jax.block_until_ready((metrics, learner.state))
  jax.profiler.start_trace(os.path.join(WORK, "trace"))
  for _ in range(FLAGS.updates):
    metrics = learner.step()
  jax.block_until_ready((metrics, learner.state))
  jax.profiler.stop_trace()
  times, names = op_times(os.path.join(WORK, "trace"), FLAGS.updates), op_names(os.path.join(WORK, "hlo"))
  top_level = sum(t for op, t in times.items() if "/while/body/" not in names.get(op, ("", ""))[1])
  print(f"{FLAGS.agent}, batch {batch_size}: op time per update {top_level / 1e3:.2f} ms "
        f"(ops outside loop bodies, summed over threads; trace and HLO in {WORK})")
  for op, t in times.most_common(FLAGS.top):
    shape, source = names.get(op, ("?", "?"))
    print(f"{t / 1e3:7.3f} ms  {op[:30]:30s} {shape[:24]:24s} {source.replace('jit(update)/', '')[-80:]}")


if __name__ == "__main__":
  app.run(main)
