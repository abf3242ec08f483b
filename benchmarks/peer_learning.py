"""The JAX peer's learning curves on this machine: SBX (Stable-Baselines-Jax) TD3 / SAC on the Control Suite.

Runs in the peer's own environment (``bash benchmarks/peer_setup.sh`` creates ``.peer-venv/``); it imports nothing
from this package. TD3 runs with the settings of the peer probe quoted in the learning-recipe issue (400-300
networks, Adam 1e-3, Gaussian exploration 0.2; SBX's own Polyak 0.005, policy delay 2, target noise 0.2), SAC at
SBX's defaults (256-256, Adam 3e-4, automatic entropy); both 1 update per frame, batch 256, no action repeat,
learning after 100 random steps. The task comes from dm_control through shimmy; the evaluation is this toolkit's
protocol: 10 deterministic episodes every 10k frames and at frame 0, on an evaluation
environment seeded ``seed + 10000``. It writes a run folder that ``benchmarks/learning.py --extra_sweeps=runs/peer``
reads: ``<out>/<task>/sbx<algo>_neutral_seed<k>/eval.csv`` (same columns as ours) and ``meta.json``.

  bash benchmarks/peer_setup.sh
  .peer-venv/bin/python benchmarks/peer_learning.py --algo=td3 --task=walker_walk --seed=0 --num_steps=100000

A finished run (its eval.csv reached --num_steps) is skipped; an unfinished one starts again from scratch.
"""
import argparse
import csv
import json
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import shimmy  # noqa: E402,F401  (registers the dm_control/* environments)

COLUMNS = ["env_steps", "learner_steps", "episodes", "return_mean", "return_std", "return_min", "return_cvar_0.1"]


def make_env(task: str, seed: int):
  domain, name = task.split("_", 1)
  env = gym.make(f"dm_control/{domain}-{name}-v0")
  env = gym.wrappers.FlattenObservation(env)
  env = gym.wrappers.TransformObservation(env, lambda o: o.astype(np.float32),
                                          gym.spaces.Box(-np.inf, np.inf, env.observation_space.shape, np.float32))
  env.reset(seed=seed)
  env.action_space.seed(seed)
  return env


def cvar(returns, alpha=0.1):
  """CVaR_alpha of the returns (the mean of the lowest alpha fraction, the boundary sample weighted fractionally)."""
  z = np.sort(np.asarray(returns, np.float64))
  n = len(z)
  weights = np.clip(alpha * n - np.arange(n), 0.0, 1.0)
  return float(np.sum(weights * z) / (alpha * n))


def evaluate(model, env, episodes):
  returns = []
  for _ in range(episodes):
    observation, _ = env.reset()
    total, done = 0.0, False
    while not done:
      action, _ = model.predict(observation, deterministic=True)
      observation, reward, terminated, truncated, _ = env.step(action)
      total += float(reward)
      done = terminated or truncated
    returns.append(total)
  return np.asarray(returns)


def finished(path, num_steps):
  if not os.path.exists(path):
    return False
  with open(path, newline="") as f:
    return any(int(r["env_steps"]) >= num_steps for r in csv.DictReader(f))


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument("--algo", choices=["td3", "sac"], default="td3")
  parser.add_argument("--task", default="walker_walk")
  parser.add_argument("--seed", type=int, default=0)
  parser.add_argument("--num_steps", type=int, default=100_000, help="frames of training")
  parser.add_argument("--eval_every", type=int, default=10_000)
  parser.add_argument("--eval_episodes", type=int, default=10)
  parser.add_argument("--out", default="runs/peer")
  args = parser.parse_args()
  import sbx
  run_dir = os.path.join(args.out, args.task, f"sbx{args.algo}_neutral_seed{args.seed}")
  eval_csv = os.path.join(run_dir, "eval.csv")
  if finished(eval_csv, args.num_steps):
    print(f"{run_dir}: finished, skipped")
    return
  os.makedirs(run_dir, exist_ok=True)
  env, eval_env = make_env(args.task, args.seed), make_env(args.task, args.seed + 10_000)
  if args.algo == "td3":
    from stable_baselines3.common.noise import NormalActionNoise
    dim = env.action_space.shape[0]
    model = sbx.TD3("MlpPolicy", env, seed=args.seed, verbose=0, learning_rate=1e-3,
                    policy_kwargs={"net_arch": [400, 300]},
                    action_noise=NormalActionNoise(np.zeros(dim), 0.2 * np.ones(dim)))
  else:
    model = sbx.SAC("MlpPolicy", env, seed=args.seed, verbose=0)
  rows, start = [], time.time()
  tmp = eval_csv + ".tmp"
  for step in range(0, args.num_steps + 1, args.eval_every):
    if step > 0:
      model.learn(total_timesteps=args.eval_every, reset_num_timesteps=False, progress_bar=False)
    returns = evaluate(model, eval_env, args.eval_episodes)
    rows.append({"env_steps": step, "learner_steps": int(getattr(model, "_n_updates", 0)),
                 "episodes": len(returns), "return_mean": float(returns.mean()), "return_std": float(returns.std()),
                 "return_min": float(returns.min()), "return_cvar_0.1": cvar(returns)})
    with open(tmp, "w", newline="") as f:
      writer = csv.DictWriter(f, COLUMNS)
      writer.writeheader()
      writer.writerows(rows)
    os.replace(tmp, eval_csv)
    print(f"{args.algo} {args.task} seed {args.seed}: {step} frames, return {returns.mean():.1f} "
          f"({time.time() - start:.0f} s)", flush=True)
  meta = {"algo": args.algo, "task": args.task, "seed": args.seed, "num_steps": args.num_steps,
          "seconds": time.time() - start, "sbx": sbx.__version__, "python": platform.python_version(),
          "date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()}, {os.cpu_count()} CPUs"}
  with open(os.path.join(run_dir, "meta.json"), "w") as f:
    json.dump(meta, f, indent=2)


if __name__ == "__main__":
  main()
