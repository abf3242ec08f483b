# The learning benchmark (issue 15): SDPG and D4PG at the Control Suite recipe (launch/run.py's defaults, the
# `control` preset: no action repeat (2 until 2026-12-22), 1 update per frame, 256-256 layer-normalised networks, Adam 3e-4, n-step 3,
# exploration 0.2, Polyak 0.005, the pre-tanh saturation penalty; SDPG: two generators, the action at layer 1),
# neutral risk, 4 tasks x 3 seeds, 100k frames.
#   .venv/bin/python launch/sweep.py --sweep_dir=runs/learning --grid=benchmarks/learning_grid.yaml
#   .venv/bin/python benchmarks/learning.py --sweep_dir=runs/learning --out_dir=benchmarks/results/learning
# Steps are frames (raw simulator steps, 1000 per episode). Evaluation: 10 deterministic episodes every 10k frames
# (and at frame 0). Resumable: run the same command again to continue; --num_steps=250000 with --tasks=walker_walk,
# cheetah_run extends those trials to 250k frames. Trials start seed-major, so a partial sweep has seed 0 everywhere.
tasks: [walker_walk, cartpole_swingup, reacher_easy, cheetah_run]
agents: [sdpg, d4pg]
risks: [neutral]
seeds: [0, 1, 2]
preset: control
num_steps: 100000
eval_every: 10000
eval_episodes: 10
checkpoint_every: 10000
