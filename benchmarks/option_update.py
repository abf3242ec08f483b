"""The update's time of one agent at the recipe under config variants, side by side in one process, and the ratios.

  python benchmarks/option_update.py --agent=sdpg --variants='recipe:;twin:num_critics=2' \
      --out=benchmarks/results/option_update_twin.json

``--variants`` is ``name:overrides`` items separated by ``;`` (overrides as ``launch/run.py --config``, empty for the
recipe itself); the first variant is the baseline of the ratios. Batch 256, walker_walk's spec, random batches; the
variants alternate, ``--repeats`` rounds of ``--updates`` updates each (``learner_speed.make_timer``), and the median
per variant is reported. Run it on a quiet machine.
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
flags.DEFINE_string("agent", "sdpg", "Agent: sdpg or d4pg.")
flags.DEFINE_string("variants", "recipe:;twin:num_critics=2", "name:overrides items separated by ';'.")
# --updates, --repeats, --batch_sizes, --risk and --out are learner_speed's flags; the first batch size is used.


def parse_variants(text: str) -> dict:
  """``"a:;b:x=1,y=2"`` -> {"a": "", "b": "x=1,y=2"}; a name without ':' or a repeated name is refused."""
  variants = {}
  for item in (s.strip() for s in text.split(";") if s.strip()):
    if ":" not in item:
      raise ValueError(f"variant {item!r} is not of the form name:overrides")
    name, overrides = (s.strip() for s in item.split(":", 1))
    if not name or name in variants:
      raise ValueError(f"variant name {name!r} is empty or repeated in {text!r}")
    variants[name] = overrides
  return variants


def main(argv):
  del argv
  variants = parse_variants(FLAGS.variants)
  spec, measure, batch_size = learner_speed.walker_spec(), risk.parse(FLAGS.risk), int(FLAGS.batch_sizes[0])
  base = experiment_config.override_config(agents.PRESETS[FLAGS.agent]["control"], f"batch_size={batch_size}")
  timers = {name: learner_speed.make_timer(agents.make_builder(FLAGS.agent,
                                                               experiment_config.override_config(base, overrides)),
                                           spec, batch_size, measure)
            for name, overrides in variants.items()}
  rates = {name: [] for name in variants}
  for _ in range(FLAGS.repeats):
    for name, timed in timers.items():
      rates[name].append(timed(FLAGS.updates))
  baseline = next(iter(variants))
  ms = {name: 1e3 / float(np.median(r)) for name, r in rates.items()}
  rows = [{"variant": name, "overrides": variants[name], "ms_per_update": ms[name],
           "ratio_to_" + baseline: ms[name] / ms[baseline], "updates_per_s_each_repeat": rates[name]}
          for name in variants]
  for row in rows:
    print(f"{FLAGS.agent} {row['variant']} ({row['overrides'] or 'recipe'}): {row['ms_per_update']:.2f} ms per "
          f"update, {row['ratio_to_' + baseline]:.3f}x {baseline}'s time", flush=True)
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps(
        {"agent": FLAGS.agent, "jax": jax.__version__, "platform": platform.platform(),
         "xla_flags": os.environ.get("XLA_FLAGS", ""), "batch_size": batch_size, "updates": FLAGS.updates,
         "repeats": FLAGS.repeats, "date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=2))


if __name__ == "__main__":
  app.run(main)
