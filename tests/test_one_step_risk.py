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
# The updates run FUSED per jitted call (lax.scan; the same computation as one call each, tests/test_fused_updates.py):
# 1000 SDPG updates took 18.7 s one per call against 14.5 s fused by 50, D4PG's 5.7 s against 3.2 s (on 2 busy cores).
FUSED = 50
SMALL = {"policy_hidden_sizes": (32, 32), "critic_hidden_sizes": (32, 32), "batch_size": 64, "min_replay_size": 64,
         "policy_learning_rate": 1e-3}
AGENT_CONFIGS = {
    "sdpg": {**SMALL, "critic_learning_rate": 3e-3},
    # rewards lie in [-5, 1.5] and end the episode: a support of [-6, 2] holds them
    "d4pg": {**SMALL, "critic_learning_rate": 1e-3, "vmin": -6.0, "vmax": 2.0},
}


def trained_action(agent: str, risk_spec: str, seed: int = 0, **overrides) -> float:
  config = dataclasses.replace(agents.PRESETS[agent]["control"], **{**AGENT_CONFIGS[agent], **overrides})
  builder = agents.make_builder(agent, config)
  spec = bandit.bandit_spec()
  data = bandit.bandit_transitions(4096, seed)
  learner = builder.make_learner(spec, risk.parse(risk_spec), seed, bandit.sampler(data, config.batch_size, seed))
  learner.updates_per_call = FUSED
  learner.step_many(UPDATES)
  policy = builder.make_policy(spec, evaluation=True)
  params = learner.get_variables(["policy"])[0]
  return float(np.asarray(policy(params, None, np.ones(1, np.float32)))[0])


def _check(agent, seed):
  neutral, averse = trained_action(agent, "neutral", seed), trained_action(agent, "cvar0.1", seed)
  # mean of the gamble 0.85 > 0.2: a -> +1; CVaR-0.1 of the gamble -5 < 0.2: a -> -1 (bandit module docstring).
  # Measured (seeds 0 / 1 / 2): SDPG neutral +1.00 / +0.99 / +1.00, cvar -0.99 / -1.00 / -1.00; D4PG neutral
  # +0.69 / +1.00 / +0.99, cvar -1.00 for all three. (SDPG's values with one generator and the action at layer 2;
  # with the recipe's twin generators and the action at layer 1 this check and the conditioned one below pass on
  # seeds 0-2 too, 2026-12-16.)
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


def test_sdpg_at_noise_levels_plays_safe_through_its_distorted_levels():
  # The generator regressed at its noise's levels (quantile_levels=noise) and the CVaR actor reading it at the
  # lowest tenth of the levels only (actor_levels=distorted: all 51 samples there, not about 5): the safe action.
  averse = trained_action("sdpg", "cvar0.1", 0, quantile_levels="noise", actor_levels="distorted")
  assert averse < -0.9, averse


def conditioned_actions(agent: str, levels, seed: int = 0, feature_scale: str = "linear"):
  """A CVaR actor conditioned on alpha in [0.05, 1] (its level fed on ``feature_scale``), trained on the bandit: its
  action at each of ``levels``."""
  from sdpg_control import conditioning
  from sdpg_control.testing import fakes
  from sdpg_control import specs
  measure = conditioning.encoded(risk.parse("cvar:0.05..1"), feature_scale)
  config = dataclasses.replace(agents.PRESETS[agent]["control"], **AGENT_CONFIGS[agent])
  builder = agents.make_builder(agent, config)
  spec = specs.make_environment_spec(fakes.FakeEnvironment(obs_dim=2, act_dim=1))  # observation + level feature
  data = bandit.bandit_transitions(4096, seed)
  ones = np.ones((4096, 2), np.float32)  # [1, level feature]; relabel() overwrites the feature
  data = data._replace(observation=ones, next_observation=ones)
  sample = bandit.sampler(data, config.batch_size, seed)
  rng = np.random.default_rng(seed + 100)
  learner = builder.make_learner(spec, measure, seed, lambda: conditioning.relabel(sample(), measure, rng))
  learner.updates_per_call = FUSED
  learner.step_many(UPDATES)
  policy = builder.make_policy(spec, evaluation=True)
  params = learner.get_variables(["policy"])[0]
  policy_at = conditioning.level_policy(policy, measure)   # the level as an argument
  return [float(np.asarray(policy_at(params, None, np.array([1.0], np.float32), level))[0]) for level in levels]


def _check_switch(agent, seed, feature_scale="linear"):
  # CVaR_alpha of the gamble beats the safe 0.2 exactly for alpha > 0.5 (bandit module docstring): the one actor
  # plays safe at alpha = 0.1 and 0.3, and gambles at alpha = 0.8 and 1.
  safe_1, safe_3, gamble_8, gamble_10 = conditioned_actions(agent, [0.1, 0.3, 0.8, 1.0], seed, feature_scale)
  assert safe_1 < -0.5 and safe_3 < -0.5, (safe_1, safe_3)
  assert gamble_8 > 0.5 and gamble_10 > 0.5, (gamble_8, gamble_10)


@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_a_conditioned_actor_switches_at_the_right_level(agent):
  # Measured at levels 0.1 / 0.3 / 0.45 / 0.55 / 0.8 / 1: SDPG seed 0: -0.99 -0.99 -0.32 0.41 0.85 0.90, seed 1:
  # -0.99 -0.99 -0.97 0.97 0.99 1.00, seed 2: -1.00 -0.99 0.47 0.66 0.98 0.99; D4PG seed 0: -0.99 -0.84 -0.68 0.58
  # 0.70 0.70. D4PG on seeds 1 and 2 (2026-12-16, at levels 0.1 / 0.3 / 0.8 / 1): -0.99 -0.82 0.75 0.73 and -0.99
  # -0.99 0.98 0.99, but late: its actor held +1 at every level through 3000 updates (saturated while the critic
  # still knew only the mean; its CVaR-0.1 of a = +1 was -2.4 and -2.2 at 1000 updates against -0.1 and 0.0 for
  # a = -1) and switched between 3000 and 4000. (Before the recipe's pre-tanh penalty and ELU torsos the same two
  # seeds ignored the level, at 0.75 and 0.50 everywhere.)
  _check_switch(agent, seed=0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_a_conditioned_actor_switches_at_the_right_level_more_seeds(agent, seed):
  _check_switch(agent, seed)


def test_a_conditioned_actor_fed_log_levels_switches_at_the_right_level():
  # --level_feature=log: the level reaches the networks as 2 ln(alpha / 0.05) / ln(20) - 1 (the switch at 0.5 is
  # feature 0.537); the losses read the level back on the same scale. SDPG switches there. D4PG does not (seed 0, at
  # levels 0.1 / 0.3 / 0.45 / 0.55 / 0.8 / 1, 2026-12-19): fed log levels -0.99 -0.72 -0.72 -0.73 0.19 0.86 after
  # 4000 updates and -0.99 -0.73 -0.72 -0.72 -0.49 0.67 after 8000, its switch between 0.8 and 1; fed linear levels
  # -0.99 -0.95 -0.94 0.64 0.71 0.71 and, after 8000, -0.99 -0.74 -0.71 -0.71 0.57 0.62 (the log scale leaves 0.54 of
  # the feature's width to the levels above 0.5, the linear scale 1.05). So D4PG's recipe keeps the linear feature.
  _check_switch("sdpg", seed=0, feature_scale="log")
