"""Slow learning tests (``bash scripts/test.sh -m slow``): each agent must learn cartpole_balance.

Both use the paper preset (these thresholds were measured with it, before the Control Suite recipe) with networks of
256-256 and batch 128 (to keep each test to minutes on 2 CPU cores), no action repeat, one update per frame after
1,000 transitions, seed 0, a final deterministic evaluation of 5 episodes. A uniformly
random policy scores 353 on average and at most 421 in 10 episodes (seed 0): both thresholds are far above that.

* D4PG (periodic target copies every 100 updates, Acme): 15,000 env steps, threshold 700.
* SDPG (soft target updates, tau = 0.001, the authors' value): 30,000 env steps, threshold 550. The slow soft target
  makes its values, and so its policy, improve more slowly than D4PG's at this budget: measured (launch/run.py with
  these settings, seed 0; evaluation means of 3 or 5 episodes) 395 at 15k steps, 563 at 20k, 643 at 30k, 685 at 40k, 982 at 50k. D4PG with the same tau = 0.001 reached only
  435 at 15k, so the difference is the target update, not the critic. Raw outputs and commands:
  benchmarks/results/cartpole_balance_single_seed/.
"""
import dataclasses

import pytest

import agents
from sdpg_control.experiments import Experiment, ExperimentConfig

SMALLER = {"policy_hidden_sizes": (256, 256), "critic_hidden_sizes": (256, 256), "batch_size": 128}
CASES = {
    "sdpg": (dataclasses.replace(agents.PRESETS["sdpg"]["paper"], **SMALLER), 30_000, 550.0),
    "d4pg": (dataclasses.replace(agents.PRESETS["d4pg"]["paper"], **SMALLER), 15_000, 700.0),
}


@pytest.mark.slow
@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_agent_learns_cartpole_balance(agent, tmp_path):
  agent_config, num_steps, threshold = CASES[agent]
  config = ExperimentConfig(task="cartpole_balance", agent=agent, seed=0, num_steps=num_steps, eval_every=10_000,
                            eval_episodes=5, min_replay_size=1000, checkpoint_every=100_000, action_repeat=1,
                            updates_per_frame=1.0)
  experiment = Experiment(config, agents.make_builder(agent, agent_config), str(tmp_path), progress=False)
  report = experiment.run()
  assert report["stats"]["mean"]["value"] >= threshold, report["stats"]["mean"]
