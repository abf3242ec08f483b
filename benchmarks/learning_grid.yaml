# The learning benchmark of issue #9: SDPG and D4PG, neutral risk, 4 tasks x 3 seeds, the same replay ratio and
# evaluation protocol for both, each agent at its own defaults (400-300 networks, batch 256, n = 51 samples / atoms).
#   .venv/bin/python launch/sweep.py --sweep_dir=runs/learning --grid=benchmarks/learning_grid.yaml
#   .venv/bin/python benchmarks/learning.py --sweep_dir=runs/learning --out_dir=benchmarks/results/learning
# Replay ratio: 0.125 updates per env step (Acme's D4PG default, samples_per_insert = 32 at batch 256), not the
# paper's 1 update per step: at 1 update per step the 24 runs would take about 11 hours on the 2-core machine this
# was run on, at 0.125 they took 1 h 57 min. Evaluation: 10 deterministic episodes every 10k env steps (and at step 0).
# Resumable: run the same command again to continue; a larger --num_steps extends finished trials.
tasks: [walker_walk, cartpole_swingup, reacher_easy, cheetah_run]
agents: [sdpg, d4pg]
risks: [neutral]
seeds: [0, 1, 2]
num_steps: 100000
eval_every: 10000
eval_episodes: 10
updates_per_step: 0.125
checkpoint_every: 10000
