"""The peer's side of benchmarks/peer_speed.py: SBX TD3 or DDPG training speed, run in ``.peer-venv`` only.

  .peer-venv/bin/python benchmarks/peer_speed_sbx.py --algo=td3 --warmup=2000 --steps=2000

400-300 networks, batch 256, 1 update per env step (train_freq 1, gradient_steps 1), learning after 1000 steps, no
action repeat, Gaussian exploration 0.1: the same widths, batch, replay ratio and warm-up as our paper preset in
benchmarks/loop_speed.py. Prints one JSON line: env steps/s over the ``--steps`` after ``--warmup``.
"""
import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import shimmy  # noqa: E402,F401  (registers the dm_control/* environments)


def main():
  parser = argparse.ArgumentParser()
  parser.add_argument("--algo", choices=["td3", "ddpg"], default="td3")
  parser.add_argument("--task", default="walker_walk")
  parser.add_argument("--warmup", type=int, default=2000)
  parser.add_argument("--steps", type=int, default=2000)
  args = parser.parse_args()
  import sbx
  from stable_baselines3.common.callbacks import BaseCallback
  from stable_baselines3.common.noise import NormalActionNoise
  domain, name = args.task.split("_", 1)
  env = gym.wrappers.FlattenObservation(gym.make(f"dm_control/{domain}-{name}-v0"))
  dim = env.action_space.shape[0]
  algo = sbx.TD3 if args.algo == "td3" else sbx.DDPG
  model = algo("MlpPolicy", env, seed=0, verbose=0, learning_rate=1e-3, batch_size=256, learning_starts=1000,
               train_freq=1, gradient_steps=1, policy_kwargs={"net_arch": [400, 300]},
               action_noise=NormalActionNoise(np.zeros(dim), 0.1 * np.ones(dim)))
  marks = {}

  class Clock(BaseCallback):
    def _on_step(self):
      if self.num_timesteps == args.warmup:
        marks["start"] = time.perf_counter()
      return True

  model.learn(total_timesteps=args.warmup + args.steps, callback=Clock(), progress_bar=False)
  seconds = time.perf_counter() - marks["start"]
  print(json.dumps({"agent": f"sbx_{args.algo}", "env_steps": args.steps, "seconds": seconds,
                    "env_steps_per_second": args.steps / seconds, "sbx": sbx.__version__}))


if __name__ == "__main__":
  main()
