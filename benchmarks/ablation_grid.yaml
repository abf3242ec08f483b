# The recipe's ablations (issue 15): each row changes one default of the Control Suite recipe, for both agents, on
# walker_walk and cheetah_run, seeds 0 and 1, 100k frames, with the learning benchmark's evaluation protocol.
#   .venv/bin/python benchmarks/ablations.py --grid=benchmarks/ablation_grid.yaml --run     # resumable, row by row
#   .venv/bin/python benchmarks/ablations.py --grid=benchmarks/ablation_grid.yaml           # the table only
# The "recipe" row is the learning benchmark's own runs (runs/learning, seeds 0 and 1). Rows run in this order, so a
# partial run has the most informative rows first. A row's keys: config (a --config string for both agents, or a
# mapping agent -> string), any launch/sweep.py grid key (preset, action_repeat, updates_per_frame, update_period), sweep_dir
# (train and read the row in that sweep instead of runs/ablations/<row>: the paper preset's row is the learning
# benchmark's paper sweep, benchmarks/learning_grid_paper.yaml, on these tasks and seeds) and baseline (the row it is
# compared with, default the recipe).
# The recipe had action repeat 2 until 2026-12-22, when the action_repeat row measured 1 better (D4PG, both tasks):
# action_repeat_2 is that recipe (the learning benchmark's seeds 0-1 of then, benchmarks/results/learning_action_repeat_2),
# and the rows measured against it keep action repeat 2 and compare with it.
tasks: [walker_walk, cheetah_run]
agents: [sdpg, d4pg]
seeds: [0, 1]
num_steps: 100000
rows:
  action_repeat_2: {action_repeat: 2}
  lr_1e-4: {config: "policy_learning_rate=1e-4,critic_learning_rate=1e-4", action_repeat: 2, baseline: action_repeat_2}
  no_layernorm: {config: {sdpg: "network=mlp,normalization=none", d4pg: "network=mlp"}, action_repeat: 2,
                 baseline: action_repeat_2}
  no_pre_tanh_penalty: {config: "pre_tanh_penalty=0"}
  n_step_5: {config: "n_step=5"}
  updates_per_frame_0.5: {updates_per_frame: 0.5}
  sigma_0.3: {config: "sigma=0.3"}
  sdpg_authors_init: {agents: [sdpg], config: {sdpg: "noise_mode=add"}}
  # not a default removed but a lead: on the one-step bandit SDPG's generator grew its tail only with a faster critic
  sdpg_critic_lr_1e-3: {agents: [sdpg], config: {sdpg: "critic_learning_rate=1e-3"}}
  sdpg_no_dqda_clipping: {agents: [sdpg], config: {sdpg: "dqda_clipping=none"}}
  paper_preset: {preset: paper, sweep_dir: runs/learning_paper}
  # Acme's support: [-150, 250] was chosen for action repeat 2 (a step earned up to 2); without it returns stay below
  # 100, so [-150, 150] has 25% finer atoms (6 instead of 8) over what the returns reach
  d4pg_support_150: {agents: [d4pg], config: {d4pg: "vmax=150"}}
  # Schedule options of the throughput issue (18), faster if they learn as well: TD3's delayed actor (the actor and
  # targets every 2nd update: 0.81x D4PG's update time) and the due updates every 2 agent steps, fused in one call
  # (SB3's train_freq 2: 0.92x D4PG's, 0.87x SDPG's per update, benchmarks/results/update_in_loop.json)
  policy_delay_2: {config: "policy_delay=2"}
  update_period_2: {update_period: 2}
  # SDPG's twin generators (num_critics=2, the clipped double-Q target) were chosen at action repeat 2 on walker_walk
  # (432 against one generator's 252); their effect without action repeat is not measured yet
  sdpg_one_generator: {agents: [sdpg], config: {sdpg: "num_critics=1"}}
