"""Throughput of distributed actors: env steps/s collected with 1, 2, 4 Ray actors, the learner's updates/s while
they run, and the cost of shipping transitions by chunk size.

  python benchmarks/distributed_speed.py --out=benchmarks/results/distributed_speed.json

SDPG at its defaults (400-300, batch 256, n = 51) on walker_walk. Three measurements:

1. ``chunks``: one actor, learning off (a replay ratio of 1e-6 updates per insert), chunk sizes 1..200, against the
   same policy acting in-process in a plain loop: what shipping chunks through Ray costs.
2. ``collect``: 1, 2 and 4 actors, learning off: env steps/s the actors deliver.
3. ``learn``: 1, 2 and 4 actors at the default replay ratio (1 update per env step): env steps/s and learner
   updates/s; the learner bounds both here.

Rates are measured between the first chunk that arrives after the warm-up (``--warmup`` env steps, which covers the
actors' start-up and compilation) and the end of the run.
"""
import functools
import json
import os
import platform
import tempfile
import time

from absl import app, flags

FLAGS = flags.FLAGS
flags.DEFINE_list("chunk_sizes", ["1", "10", "50", "200"], "Chunk sizes of measurement 1.")
flags.DEFINE_list("num_actors", ["1", "2", "4"], "Actor counts of measurements 2 and 3.")
flags.DEFINE_integer("collect_steps", 6000, "Env steps per collection-only run (after the warm-up).")
flags.DEFINE_integer("learn_steps", 1500, "Env steps per learning run (after the warm-up).")
flags.DEFINE_integer("warmup", 1500, "Env steps before timing starts.")
flags.DEFINE_integer("chunk_size", 50, "Chunk size of measurements 2 and 3.")
flags.DEFINE_string("task", "walker_walk", "Task.")
flags.DEFINE_string("out", "", "Write the results as JSON here.")


def _run(num_actors, chunk_size, updates_per_step, steps):
  import agents
  from sdpg_control.experiments import ExperimentConfig
  from sdpg_control.experiments.distributed import DistributedExperiment
  total = FLAGS.warmup + steps
  marks = []
  config = ExperimentConfig(task=FLAGS.task, agent="sdpg", seed=0, num_steps=total, eval_every=10 ** 9,
                            eval_episodes=1, updates_per_frame=updates_per_step, action_repeat=1,
                            checkpoint_every=10 ** 9, learner_log_every=10 ** 9)
  with tempfile.TemporaryDirectory() as workdir:
    experiment = DistributedExperiment(
        config, functools.partial(agents.make_builder, "sdpg", agents.PRESETS["sdpg"]["paper"]), workdir,
        num_actors=num_actors,
        chunk_size=chunk_size, refresh_every=1000, progress=False,
        on_chunk=lambda e: marks.append((time.perf_counter(), e.counter.get("train_steps"),
                                         e.counter.get("learner_steps"))))
    experiment._evaluate = lambda scheduled: ({}, None)  # no evaluation episodes in a throughput run
    experiment._finish = lambda: {}
    experiment.run()
  start = next(m for m in marks if m[1] >= FLAGS.warmup)
  end = marks[-1]
  seconds = end[0] - start[0]
  return {"num_actors": num_actors, "chunk_size": chunk_size, "updates_per_step": updates_per_step,
          "env_steps_per_second": (end[1] - start[1]) / seconds,
          "updates_per_second": (end[2] - start[2]) / seconds, "seconds": seconds}


def _in_process_acting():
  """Env steps/s of the same behaviour policy in a plain in-process loop (no learning, no Ray)."""
  import numpy as np
  import agents
  from sdpg_control import actors, envs, specs
  builder = agents.make_builder("sdpg")
  env = envs.make_environment(FLAGS.task, 0)
  spec = specs.make_environment_spec(env)
  learner = builder.make_learner(spec, __import__("risk").parse("neutral"), 0, sample=lambda: None)
  actor = actors.FeedForwardActor(builder.make_policy(spec, evaluation=False), learner, 1)
  timestep = env.reset()
  for _ in range(200):  # warm up
    timestep = env.step(actor.select_action(timestep.observation))
  steps, start = 0, time.perf_counter()
  while steps < FLAGS.collect_steps:
    if timestep.last():
      timestep = env.reset()
    timestep = env.step(np.asarray(actor.select_action(timestep.observation)))
    steps += 1
  return {"env_steps_per_second": steps / (time.perf_counter() - start)}


def main(argv):
  del argv
  import ray
  import jax
  from sdpg_control.experiments import local_ray
  local_ray.init(num_cpus=max(os.cpu_count(), max(int(n) for n in FLAGS.num_actors)),
           runtime_env={"env_vars": {"MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"}})
  results = {"in_process_acting": _in_process_acting(), "chunks": [], "collect": [], "learn": []}
  print(f"in-process acting: {results['in_process_acting']['env_steps_per_second']:.0f} env steps/s", flush=True)
  for chunk in FLAGS.chunk_sizes:
    r = _run(1, int(chunk), 1e-6, FLAGS.collect_steps)
    results["chunks"].append(r)
    print(f"chunks: 1 actor, chunk {chunk}: {r['env_steps_per_second']:.0f} env steps/s", flush=True)
  for n in FLAGS.num_actors:
    r = _run(int(n), FLAGS.chunk_size, 1e-6, FLAGS.collect_steps)
    results["collect"].append(r)
    print(f"collect: {n} actors: {r['env_steps_per_second']:.0f} env steps/s", flush=True)
  for n in FLAGS.num_actors:
    r = _run(int(n), FLAGS.chunk_size, 1.0, FLAGS.learn_steps)
    results["learn"].append(r)
    print(f"learn: {n} actors: {r['env_steps_per_second']:.1f} env steps/s, {r['updates_per_second']:.1f} updates/s",
          flush=True)
  results["setting"] = {"task": FLAGS.task, "agent": "sdpg defaults (400-300, batch 256, n = 51)",
                        "chunk_size": FLAGS.chunk_size, "warmup": FLAGS.warmup,
                        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs", "jax": jax.__version__,
                        "ray": ray.__version__, "date": time.strftime("%Y-%m-%d")}
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.atomic_write(FLAGS.out, json.dumps(results, indent=2))


if __name__ == "__main__":
  app.run(main)
