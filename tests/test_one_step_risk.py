"""The one-step check with a known answer (sdpg_control.testing.bandit): trained on the same random-action data, a
risk-neutral actor takes the gamble (higher mean) and a CVaR-0.1 actor plays safe (better lower tail), for both
agents: SDPG through its samples, D4PG through its categorical distribution."""
import dataclasses

import numpy as np
import pytest

import agents
import risk
from sdpg_control.testing import bandit

# Offline, 4000 updates on 4096 random-action transitions. SDPG's generator grows the bandit's -5 tail slowly from
# its narrow start: at critic lr 1e-3 and 1500 updates its CVaR-0.1 of the gamble was still -0.6 instead of -5 (seed
# 1), and its CVaR actor stayed with the gamble; at 3e-3 and 4000 updates it was -4.0 / -1.5 / -2.3 on seeds 0 / 1 / 2
# and every actor chose right. D4PG's categorical critic reached -4.9 / -4.8 / -4.9 at lr 1e-3 (at 3e-3 its mean
# estimate of the gamble swung between -0.2 and 1.1 and its neutral actor wandered).
UPDATES = 4000
SMALL = {"policy_hidden_sizes": (32, 32), "critic_hidden_sizes": (32, 32), "batch_size": 64, "min_replay_size": 64,
         "policy_learning_rate": 1e-3}
AGENT_CONFIGS = {
    "sdpg": {**SMALL, "critic_learning_rate": 3e-3},
    # rewards lie in [-5, 1.5] and end the episode: a support of [-6, 2] holds them
    "d4pg": {**SMALL, "critic_learning_rate": 1e-3, "vmin": -6.0, "vmax": 2.0},
}


def trained_action(agent: str, risk_spec: str, seed: int = 0) -> float:
  config = dataclasses.replace(agents.PRESETS[agent]["control"], **AGENT_CONFIGS[agent])
  builder = agents.make_builder(agent, config)
  spec = bandit.bandit_spec()
  data = bandit.bandit_transitions(4096, seed)
  learner = builder.make_learner(spec, risk.parse(risk_spec), seed, bandit.sampler(data, config.batch_size, seed))
  for _ in range(UPDATES):
    learner.step()
  policy = builder.make_policy(spec, evaluation=True)
  params = learner.get_variables(["policy"])[0]
  return float(np.asarray(policy(params, None, np.zeros(1, np.float32)))[0])


def _check(agent, seed):
  neutral, averse = trained_action(agent, "neutral", seed), trained_action(agent, "cvar0.1", seed)
  # mean of the gamble 0.85 > 0.2: a -> +1; CVaR-0.1 of the gamble -5 < 0.2: a -> -1 (bandit module docstring).
  # Measured (seeds 0 / 1 / 2): SDPG neutral +1.00 / +0.99 / +1.00, cvar -0.99 / -1.00 / -1.00; D4PG neutral
  # +0.69 / +1.00 / +0.99, cvar -1.00 for all three.
  assert neutral > 0.5, neutral
  assert averse < -0.9, averse


@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_neutral_gambles_and_cvar_plays_safe(agent):
  _check(agent, seed=0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_neutral_gambles_and_cvar_plays_safe_more_seeds(agent, seed):
  _check(agent, seed)
