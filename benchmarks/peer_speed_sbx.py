"""The peer's side of benchmarks/peer_speed.py: SBX TD3 or DDPG training speed, run in ``.peer-venv`` only.

  .peer-venv/bin/python benchmarks/peer_speed_sbx.py --algo=td3 --warmup=2000 --steps=2000

Default (``--setting=paper``): 400-300 networks, batch 256, 1 update per env step (train_freq 1, gradient_steps 1),
learning after 1000 transitions, no action repeat, Gaussian exploration 0.1: the same widths, batch, replay ratio and
warm-up as our paper preset in benchmarks/loop_speed.py. ``--setting=recipe``: 256-256 networks, our recipe's.
``--action_repeat`` (default 1): k > 1 holds each action k frames and sums the rewards (a wrapper), with k gradient
steps per agent step (1 per frame); the recipe had 2 until 2026-12-22, the earlier recipe JSONs were measured so. Prints one JSON line: frames (env steps) per second over the ``--steps`` frames after ``--warmup``, and
the seconds of that window spent inside ``model.train`` (``update_seconds``: the updates with SB3's replay sampling;
``train`` reads its losses back with ``.item()``, so each call has finished when it returns) and the updates run.
"""
import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import shimmy  # noqa: E402,F401  (registers the dm_control/* environments)


class ActionRepeat(gym.Wrapper):
  """Holds each action for ``repeat`` frames and sums their rewards (our environments' action repeat)."""

  def __init__(self, env, repeat):
    super().__init__(env)
    self._repeat = repeat

  def step(self, action):
    total = 0.0
    for _ in range(self._repeat):
      observation, reward, terminated, truncated, info = self.env.step(action)
      total += reward
      if terminated or truncated:
        break
    return observation, total, terminated, truncated, info


def main():
  parser = argparse.ArgumentParser()
  parser.add_argument("--algo", choices=["td3", "ddpg"], default="td3")
  parser.add_argument("--task", default="walker_walk")
  parser.add_argument("--warmup", type=int, default=2000)
  parser.add_argument("--steps", type=int, default=2000)
  parser.add_argument("--setting", choices=["paper", "recipe"], default="paper")
  parser.add_argument("--action_repeat", type=int, default=1)
  args = parser.parse_args()
  if args.action_repeat < 1:
    parser.error(f"--action_repeat must be >= 1, got {args.action_repeat}")
  repeat, widths = args.action_repeat, ([400, 300] if args.setting == "paper" else [256, 256])
  import sbx
  from stable_baselines3.common.callbacks import BaseCallback
  from stable_baselines3.common.noise import NormalActionNoise
  domain, name = args.task.split("_", 1)
  env = gym.wrappers.FlattenObservation(gym.make(f"dm_control/{domain}-{name}-v0"))
  if repeat > 1:
    env = ActionRepeat(env, repeat)
  dim = env.action_space.shape[0]
  algo = sbx.TD3 if args.algo == "td3" else sbx.DDPG
  model = algo("MlpPolicy", env, seed=0, verbose=0, learning_rate=1e-3, batch_size=256, learning_starts=1000,
               train_freq=1, gradient_steps=repeat, policy_kwargs={"net_arch": widths},
               action_noise=NormalActionNoise(np.zeros(dim), 0.1 * np.ones(dim)))
  marks = {"update_seconds": 0.0, "updates": 0}
  train = model.train

  def timed_train(gradient_steps, batch_size):
    start = time.perf_counter()
    train(gradient_steps=gradient_steps, batch_size=batch_size)
    if "start" in marks:
      marks["update_seconds"] += time.perf_counter() - start
      marks["updates"] += gradient_steps

  model.train = timed_train   # SB3's learn() calls self.train(...): the instance attribute comes first

  class Clock(BaseCallback):
    def _on_step(self):
      if self.num_timesteps * repeat == args.warmup:
        marks["start"] = time.perf_counter()
      return True

  model.learn(total_timesteps=(args.warmup + args.steps) // repeat, callback=Clock(), progress_bar=False)
  seconds = time.perf_counter() - marks["start"]
  print(json.dumps({"agent": f"sbx_{args.algo}", "setting": args.setting, "action_repeat": repeat, "env_steps": args.steps,
                    "env_steps_per_second": args.steps / seconds, "update_seconds": marks["update_seconds"],
                    "updates": marks["updates"], "wall_seconds": seconds, "sbx": sbx.__version__}))


if __name__ == "__main__":
  main()
