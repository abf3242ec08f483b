"""Why an update costs more inside the training loop than alone: the same update timed with other work between calls.

  python benchmarks/update_in_loop.py --agents=d4pg --updates=100 --repeats=5 \
      --out=benchmarks/results/update_in_loop.json

The throughput issue's lead: the recipe update timed back to back (``update_bound.py``, ``donation_update.py``) is
cheaper than the same update inside ``launch/run.py``'s loop, where each update is followed by an acting step and an
environment step. Each variant is one fresh learner at the recipe (``control``; batch 256, walker_walk's spec, a
fixed host batch as the replay gives it, the loop's donation), and only the ``step_many`` calls are timed:

- ``alone``: one update per call, back to back;
- ``act_env``: one update per call, then what the loop does between two updates without action repeat: one
  ``select_action`` of the agent's behaviour policy and one ``walker_walk`` step (not timed);
- ``flush``: one update per call, then a pass over a 32 MB buffer (evicts this CPU's caches; not timed);
- ``idle``: one update per call, then ``--idle_ms`` of sleep (XLA's worker thread parks; not timed);
- ``fused2``: two updates per jitted call (``updates_per_call = 2``, as ``--update_period=2`` runs them), per update.

The variants alternate within each of ``--repeats`` rounds, in one process; the median per variant and its ratio
to ``alone`` per round are reported. Pin it to one core (``taskset -c 1``) on a quiet machine, as the runs are.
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
from sdpg_control import actors, envs, specs
from sdpg_control.experiments import config as experiment_config
from sdpg_control.experiments import sweep

import learner_speed  # noqa: E402  (the benchmarks folder is on sys.path when run as a script)

FLAGS = flags.FLAGS
flags.DEFINE_list("agents", ["d4pg", "sdpg"], "Agents.")
flags.DEFINE_list("cases", ["alone", "act_env", "flush", "idle", "fused2"], "The cases to time (see the docstring).")
flags.DEFINE_float("idle_ms", 1.0, "Sleep between updates of the 'idle' variant, ms (about one acting and env step).")
flags.DEFINE_integer("flush_mb", 32, "Buffer the 'flush' variant passes over between updates, MB.")
# --updates, --repeats, --batch_sizes and --out are learner_speed's flags; the first batch size is used.

VARIANTS = ("alone", "act_env", "flush", "idle", "fused2")


def between_work(variant: str, builder, env_spec, learner, idle_ms: float, flush_mb: int):
  """The untimed work after each call of ``variant``: a function of no arguments (or None)."""
  if variant == "act_env":
    env = envs.make_environment("walker_walk", 0)
    actor = actors.FeedForwardActor(builder.make_policy(env_spec, evaluation=False), learner, seed=0)
    state = {"timestep": env.reset()}

    def act_env():
      timestep = state["timestep"]
      if timestep.last():
        timestep = env.reset()
      state["timestep"] = env.step(actor.select_action(timestep.observation))
    return act_env
  if variant == "flush":
    buffer = np.ones(flush_mb * 2 ** 20 // 8)
    return lambda: buffer.__iadd__(1.0)       # reads and writes every cache line of the buffer
  if variant == "idle":
    return lambda: time.sleep(idle_ms / 1e3)
  return None


def make_timer(variant: str, builder, spec, env_spec, batch_size: int, idle_ms: float = 1.0, flush_mb: int = 32):
  """A function of a number of updates -> ms per update, over only the learner's calls, for a fresh learner."""
  batch = learner_speed.random_batch(spec, batch_size)
  learner = builder.make_learner(spec, risk.parse("neutral"), seed=0, sample=lambda: batch)
  learner.donate_state = True                 # as the training loop runs it
  per_call = 2 if variant == "fused2" else 1
  learner.updates_per_call = per_call
  work = between_work(variant, builder, env_spec, learner, idle_ms, flush_mb)
  for _ in range(3):                          # compile and warm up
    learner.step_many(per_call)
    if work is not None:
      work()

  def timed(num_updates: int) -> float:
    spent = 0.0
    calls = max(1, num_updates // per_call)
    for _ in range(calls):
      start = time.perf_counter()
      learner.step_many(per_call)             # reads the metrics back: waits for the updates
      spent += time.perf_counter() - start
      if work is not None:
        work()
    return 1e3 * spent / (calls * per_call)

  return timed


def main(argv):
  del argv
  unknown = sorted(set(FLAGS.cases) - set(VARIANTS))
  if unknown or "alone" not in FLAGS.cases:
    raise app.UsageError(f"--cases={','.join(FLAGS.cases)}: allowed {', '.join(VARIANTS)}, and 'alone' (the "
                         "ratios' reference) must be among them")
  env_spec = specs.make_environment_spec(envs.make_environment("walker_walk", 0))
  spec, batch_size = learner_speed.walker_spec(), int(FLAGS.batch_sizes[0])
  results = {"jax": jax.__version__, "platform": platform.platform(), "xla_flags": os.environ.get("XLA_FLAGS", ""),
             "affinity": sorted(os.sched_getaffinity(0)), "batch_size": batch_size, "updates": FLAGS.updates,
             "repeats": FLAGS.repeats, "idle_ms": FLAGS.idle_ms, "flush_mb": FLAGS.flush_mb,
             "date": time.strftime("%Y-%m-%d"), "rows": []}
  for agent in FLAGS.agents:
    config = experiment_config.override_config(agents.PRESETS[agent]["control"], f"batch_size={batch_size}")
    builder = agents.make_builder(agent, config)
    timers = {v: make_timer(v, builder, spec, env_spec, batch_size, FLAGS.idle_ms, FLAGS.flush_mb)
              for v in FLAGS.cases}
    ms = {v: [] for v in FLAGS.cases}
    for _ in range(FLAGS.repeats):
      for variant, timed in timers.items():
        ms[variant].append(timed(FLAGS.updates))
    row = {"agent": agent, "ms_per_update_each_round": ms,
           "median_ms": {v: float(np.median(x)) for v, x in ms.items()},
           "ratio_to_alone_each_round": {v: [a / b for a, b in zip(x, ms["alone"])] for v, x in ms.items()}}
    row["ratio_to_alone"] = {v: float(np.median(r)) for v, r in row["ratio_to_alone_each_round"].items()}
    results["rows"].append(row)
    for v in FLAGS.cases:
      rounds = ", ".join(f"{r:.2f}" for r in row["ratio_to_alone_each_round"][v])
      print(f"{agent} {v}: {row['median_ms'][v]:.2f} ms per update, {row['ratio_to_alone'][v]:.2f}x alone "
            f"(per round {rounds})", flush=True)
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    sweep.atomic_write(FLAGS.out, json.dumps(results, indent=2))


if __name__ == "__main__":
  app.run(main)
