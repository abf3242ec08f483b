"""TD3's policy delay (issue 18): with ``policy_delay=d`` the critic steps at every update, the actor and the Polyak
targets at every d-th, and that d-th update is exactly the undelayed update of the state it starts from."""
import dataclasses

import jax
import numpy as np
import pytest

import risk
from agents.d4pg import D4PGConfig
from agents.d4pg import learning as d4pg_learning
from agents.d4pg.builder import D4PGBuilder
from agents.sdpg import SDPGConfig
from agents.sdpg import learning as sdpg_learning
from agents.sdpg.builder import SDPGBuilder
from sdpg_control import learners
from sdpg_control.experiments import config as experiment_config
from sdpg_control.testing import agents as agent_testing

# one generator (the recipe has two): the delay does not depend on it, and two generators run the critic twice
SDPG_TINY = SDPGConfig(policy_hidden_sizes=(16, 16), critic_hidden_sizes=(16, 12), num_samples=7, batch_size=8,
                       num_critics=1)
D4PG_TINY = D4PGConfig(policy_hidden_sizes=(16, 16), critic_hidden_sizes=(16, 16), num_atoms=11, vmin=-10.0,
                       vmax=10.0, batch_size=8)


def _updates_and_batches(agent, delay):
  """(undelayed update, delayed update, initial state, two batches), all jitted/drawn from seed 0."""
  spec = agent_testing.fake_spec()
  measure = risk.parse("cvar0.25")
  sample = agent_testing.batch_sampler(spec, 8)
  if agent == "sdpg":
    builder = SDPGBuilder(SDPG_TINY)
    networks = builder.make_networks(spec)
    make = lambda c: jax.jit(sdpg_learning.make_update(networks, c, measure))
    noise = sdpg_learning.NoiseSampler(1, 8, SDPG_TINY.num_samples, networks.noise_dim, networks.act_dim)
    batches = [sdpg_learning.SDPGBatch(sample(), noise()) for _ in range(2)]
    state = sdpg_learning.make_initial_state(networks, SDPG_TINY, jax.random.PRNGKey(0))
    config = SDPG_TINY
  else:
    builder = D4PGBuilder(D4PG_TINY)
    networks = builder.make_networks(spec)
    make = lambda c: jax.jit(d4pg_learning.make_update(networks, c, measure))
    batches = [sample() for _ in range(2)]
    state = d4pg_learning.make_initial_state(networks, D4PG_TINY, jax.random.PRNGKey(0))
    config = D4PG_TINY
  return make(config), make(dataclasses.replace(config, policy_delay=delay)), state, batches


def _assert_same(a, b):
  for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
    np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-6, atol=1e-7)


def _assert_differ(a, b):
  assert any(not np.allclose(np.asarray(x), np.asarray(y))
             for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)))


@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_delay_two_holds_the_actor_and_targets_then_runs_the_full_update(agent):
  full, delayed, s0, (b0, b1) = _updates_and_batches(agent, delay=2)
  # Update 1 (1 % 2 != 0): the critic steps as in the full update; the actor, its optimiser and both targets hold.
  s1, m1 = delayed(s0, b0)
  f1, fm1 = full(s0, b0)
  _assert_same((s1.critic_params, s1.critic_opt_state), (f1.critic_params, f1.critic_opt_state))
  _assert_same((s1.policy_params, s1.policy_opt_state, s1.target_policy_params, s1.target_critic_params),
               (s0.policy_params, s0.policy_opt_state, s0.target_policy_params, s0.target_critic_params))
  _assert_differ(s1.critic_params, s0.critic_params)
  assert float(m1["actor_loss"]) == 0.0 and float(m1["policy_grad_norm"]) == 0.0   # no actor step: zeros
  np.testing.assert_allclose(float(m1["critic_loss"]), float(fm1["critic_loss"]), rtol=1e-6)
  assert set(m1) == set(fm1) and list(m1) == list(fm1)   # same learner.csv columns, same order
  # Update 2 (2 % 2 == 0) is the full update of the state it starts from: actor, critic and targets all move.
  s2, m2 = delayed(s1, b1)
  f2, fm2 = full(s1, b1)
  _assert_same(s2, f2)
  for key in fm2:
    np.testing.assert_allclose(float(m2[key]), float(fm2[key]), rtol=1e-5, atol=1e-7, err_msg=key)
  _assert_differ(s2.policy_params, s1.policy_params)
  _assert_differ(s2.target_critic_params, s1.target_critic_params)
  assert int(s2.steps) == 2


def test_every_runs_the_step_only_at_multiples_of_the_period():
  step = lambda x: (x + 1.0, {"m": x * 2.0})
  hold = lambda x: x
  run = jax.jit(lambda count, x: learners.every(3, count, step, hold, x))
  # count 3 and 6: step (3 -> 4, metric 6); count 4: hold (3 stays 3, metric zeros)
  assert [float(v) for v in jax.tree_util.tree_leaves(run(3, 3.0))] == [4.0, 6.0]
  assert [float(v) for v in jax.tree_util.tree_leaves(run(4, 3.0))] == [3.0, 0.0]
  assert [float(v) for v in jax.tree_util.tree_leaves(run(6, 3.0))] == [4.0, 6.0]
  # period 1 is the step itself, no cond
  assert learners.every(1, 5, step, hold, 2.0) == (3.0, {"m": 4.0})


@pytest.mark.parametrize("config", [SDPG_TINY, D4PG_TINY])
@pytest.mark.parametrize("bad", [0, -1, 1.5, True, 1001])
def test_policy_delay_refuses_bad_values(config, bad):
  with pytest.raises(ValueError, match="policy_delay"):
    dataclasses.replace(config, policy_delay=bad)


def test_target_lag_counts_the_delay():
  experiment = experiment_config.ExperimentConfig(task="walker_walk", updates_per_frame=1.0)
  # tau 0.005 every update at 1 update per frame: 1 / 0.005 = 200 frames; every 2nd update: 400 frames
  assert experiment_config.target_lag_frames(SDPG_TINY, experiment) == pytest.approx(200.0)
  assert experiment_config.target_lag_frames(dataclasses.replace(SDPG_TINY, policy_delay=2),
                                             experiment) == pytest.approx(400.0)


def test_old_run_folders_read_as_undelayed():
  description = {"format": experiment_config.RUN_FORMAT, "agent": "d4pg", "agent_config": {"batch_size": 8}}
  assert experiment_config.upgrade_run_description(description)["agent_config"]["policy_delay"] == 1
  description = {"format": experiment_config.RUN_FORMAT, "agent": "sdpg", "agent_config": {"batch_size": 8}}
  assert experiment_config.upgrade_run_description(description)["agent_config"]["policy_delay"] == 1
