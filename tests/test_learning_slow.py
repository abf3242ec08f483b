"""Slow learning tests (``bash scripts/test.sh -m slow``): each agent must learn cartpole_balance.

Budget: 15,000 environment steps (15 episodes of 1,000 steps), one update per step after 1,000 transitions, networks of
256-256 and batch 128 (smaller than the defaults, to keep each test to a few minutes on 2 CPU cores), seed 0.
Threshold: a final deterministic evaluation (5 episodes) mean return of at least 700. A uniformly random policy scores
353 on average and at most 421 in 10 episodes (seed 0), so it never reaches it.
"""
import pytest

import agents
from agents.d4pg import D4PGConfig
from agents.sdpg import SDPGConfig
from sdpg_control.experiments import Experiment, ExperimentConfig

THRESHOLD = 700.0
CONFIGS = {
    "sdpg": SDPGConfig(policy_hidden_sizes=(256, 256), critic_hidden_sizes=(256, 256), batch_size=128),
    "d4pg": D4PGConfig(policy_hidden_sizes=(256, 256), critic_hidden_sizes=(256, 256), batch_size=128),
}


@pytest.mark.slow
@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_agent_learns_cartpole_balance(agent, tmp_path):
  config = ExperimentConfig(task="cartpole_balance", agent=agent, seed=0, num_steps=15_000, eval_every=5_000,
                            eval_episodes=5, min_replay_size=1000, checkpoint_every=100_000)
  experiment = Experiment(config, agents.make_builder(agent, CONFIGS[agent]), str(tmp_path), progress=False)
  report = experiment.run()
  assert report["stats"]["mean"]["value"] >= THRESHOLD, report["stats"]["mean"]
