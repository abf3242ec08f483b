# The learning benchmark of issue #9: SDPG and D4PG, neutral risk, 4 tasks x 3 seeds, the same replay ratio
# (1 update per env step, the paper's Algorithm 1) and evaluation protocol (10 deterministic episodes every 10k env
# steps) for both, each agent at its own defaults (400-300 networks, batch 256).
#   .venv/bin/python launch/sweep.py --sweep_dir=runs/learning --grid=benchmarks/learning_grid.yaml
# Resumable: run the same command again to continue; a larger --num_steps extends finished trials.
tasks: [walker_walk, cartpole_swingup, reacher_easy, cheetah_run]
agents: [sdpg, d4pg]
risks: [neutral]
seeds: [0, 1, 2]
num_steps: 100000
eval_every: 10000
eval_episodes: 10
updates_per_step: 1.0
checkpoint_every: 10000
