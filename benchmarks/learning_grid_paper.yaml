# The paper preset's row of the learning benchmark (issue 15): both agents at the SDPG paper's settings
# (launch/run.py --preset=paper: no action repeat, 1 update per frame, 400-300 ReLU networks, Adam 1e-4, n-step 5,
# exploration 0.3, no saturation penalty), the same tasks, seeds, budget and evaluation as learning_grid.yaml.
#   .venv/bin/python launch/sweep.py --sweep_dir=runs/learning_paper --grid=benchmarks/learning_grid_paper.yaml
tasks: [walker_walk, cartpole_swingup, reacher_easy, cheetah_run]
agents: [sdpg, d4pg]
risks: [neutral]
seeds: [0, 1, 2]
preset: paper
num_steps: 100000
eval_every: 10000
eval_episodes: 10
checkpoint_every: 10000
