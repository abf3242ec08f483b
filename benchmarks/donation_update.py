"""The learner's update time with and without donating the old state's buffers (``JaxLearner.donate_state``).

  python benchmarks/donation_update.py --agents=d4pg,sdpg --updates=100 --repeats=5 \
      --out=benchmarks/results/donation_update.json

Both agents at the recipe (``control``), batch 256, walker_walk's spec, host (numpy) batches as the replay gives
them, and the training loop's call: ``step_many(2)`` with 2 updates per jitted call (action repeat 2, 1 update per
frame). The two variants alternate, ``--repeats`` rounds of ``--updates`` updates each, in one process; the median
per variant is reported with the per-round ratios. Run it on a quiet machine.
"""
import json
import os
import platform
import time

from absl import app, flags

import jax
import numpy as np

import agents
import risk
from sdpg_control.experiments import config as experiment_config
from sdpg_control.experiments import sweep

import learner_speed  # noqa: E402  (the benchmarks folder is on sys.path when run as a script)

FLAGS = flags.FLAGS
flags.DEFINE_list("agents", ["d4pg", "sdpg"], "Agents.")
flags.DEFINE_integer("per_call", 2, "Updates per step_many call (and per jitted call), as the loop runs them.")
# --updates, --repeats, --batch_sizes and --out are learner_speed's flags; the first batch size is used.

VARIANTS = ("plain", "donated")


def make_timer(builder, spec, batch_size, donate, per_call):
  """A function of a number of updates -> updates/s, for a fresh learner that donates its state or not."""
  batch = learner_speed.random_batch(spec, batch_size)
  learner = builder.make_learner(spec, risk.parse("neutral"), seed=0, sample=lambda: batch)
  learner.updates_per_call = per_call
  learner.donate_state = donate
  for _ in range(3):  # compile and warm up
    learner.step_many(per_call)

  def timed(num_updates):
    start = time.perf_counter()
    for _ in range(num_updates // per_call):
      learner.step_many(per_call)             # reads the metrics back: waits for the updates
    jax.block_until_ready(learner.state)
    return (num_updates // per_call) * per_call / (time.perf_counter() - start)

  return timed


def main(argv):
  del argv
  spec, batch_size = learner_speed.walker_spec(), int(FLAGS.batch_sizes[0])
  results = {"jax": jax.__version__, "platform": platform.platform(), "xla_flags": os.environ.get("XLA_FLAGS", ""),
             "batch_size": batch_size, "per_call": FLAGS.per_call, "updates": FLAGS.updates,
             "repeats": FLAGS.repeats, "date": time.strftime("%Y-%m-%d"), "rows": []}
  for agent in FLAGS.agents:
    config = experiment_config.override_config(agents.PRESETS[agent]["control"], f"batch_size={batch_size}")
    builder = agents.make_builder(agent, config)
    timers = {name: make_timer(builder, spec, batch_size, name == "donated", FLAGS.per_call) for name in VARIANTS}
    rates = {name: [] for name in VARIANTS}
    for _ in range(FLAGS.repeats):
      for name, timed in timers.items():
        rates[name].append(timed(FLAGS.updates))
    ms = {name: 1e3 / float(np.median(r)) for name, r in rates.items()}
    row = {"agent": agent, "plain_ms": ms["plain"], "donated_ms": ms["donated"],
           "ratio_donated_over_plain": ms["donated"] / ms["plain"],
           "ratio_each_round": [p / d for p, d in zip(rates["plain"], rates["donated"])],
           "updates_per_s_each_round": rates}
    results["rows"].append(row)
    print(f"{agent}: plain {row['plain_ms']:.2f} ms, donated {row['donated_ms']:.2f} ms per update (donated / plain "
          f"= {row['ratio_donated_over_plain']:.3f}; per round "
          f"{', '.join(f'{r:.2f}' for r in row['ratio_each_round'])})", flush=True)
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps(results, indent=2))


if __name__ == "__main__":
  app.run(main)
