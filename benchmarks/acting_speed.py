"""Microseconds per acting step (FeedForwardActor.select_action with the behaviour policy) of SDPG and D4PG.

  python benchmarks/acting_speed.py

Default networks on walker_walk's spec, untrained parameters, one observation; the best of 5 rounds of 500 calls.
"""
import time

import risk
from agents import make_builder
from sdpg_control import actors, envs, specs


def main():
  env = envs.make_environment("walker_walk", 0)
  spec = specs.make_environment_spec(env)
  observation = env.reset().observation
  for name in ("sdpg", "d4pg"):
    builder = make_builder(name)
    learner = builder.make_learner(spec, risk.parse("neutral"), 0, lambda: None)
    actor = actors.FeedForwardActor(builder.make_policy(spec, evaluation=False), learner, seed=0)
    for _ in range(10):
      actor.select_action(observation)
    rounds = []
    for _ in range(5):
      start = time.perf_counter()
      for _ in range(500):
        actor.select_action(observation)
      rounds.append((time.perf_counter() - start) / 500 * 1e6)
    print(f"{name}: {min(rounds):.1f} us per select_action")


if __name__ == "__main__":
  main()
