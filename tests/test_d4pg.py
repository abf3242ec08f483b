import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import rlax

import risk
from agents.d4pg import D4PGBuilder, D4PGConfig
from agents.d4pg import losses
from agents.d4pg.builder import suggest_support
from agents.d4pg.networks import make_networks
from sdpg_control.testing import agents as agent_testing

ATOMS = jnp.array([-2.0, -1.0, 0.0, 1.0, 2.0])


@pytest.mark.parametrize("probs_t, r, d, expected", [
    # all mass at 0; r = .5, d = 1: target atom .5 lies halfway between 0 and 1 -> .5 / .5
    ([0, 0, 1, 0, 0], 0.5, 1.0, [0, 0, .5, .5, 0]),
    # non-terminal, d = .9, r = .1, mass .5 at -1 and .5 at 1: -> .1 - .9 = -.8 and .1 + .9 = 1.0
    # -.8 is .2 from -1 and .8 from 0: .5 * .8 = .4 to -1, .5 * .2 = .1 to 0; 1.0 lands on atom 1 -> .5
    ([0, .5, 0, .5, 0], 0.1, 0.9, [0, .4, .1, .5, 0]),
    # terminal (d = 0), r = 1.3: all mass at 1.3 -> .7 to atom 1, .3 to atom 2
    ([.2, .2, .2, .2, .2], 1.3, 0.0, [0, 0, 0, .7, .3]),
    # terminal, r = 3 is beyond vmax = 2: everything is clipped onto the last atom
    ([.2, .2, .2, .2, .2], 3.0, 0.0, [0, 0, 0, 0, 1]),
])
def test_projection_of_the_target_by_hand(probs_t, r, d, expected):
  probs_t = jnp.array(probs_t, jnp.float32)
  target = rlax.categorical_l2_project(r + d * ATOMS, probs_t, ATOMS)
  np.testing.assert_allclose(target, expected, atol=1e-6)
  # The loss is the cross-entropy against that target; with p = (.1, .2, .3, .2, .2):
  p = jnp.array([.1, .2, .3, .2, .2])
  loss = losses.categorical_critic_loss(jnp.log(p), r, d, jnp.log(jnp.maximum(probs_t, 1e-30)), ATOMS)
  np.testing.assert_allclose(loss, -jnp.sum(jnp.array(expected) * jnp.log(p)), rtol=1e-5)


def test_cross_entropy_value():
  # target (0, 0, .5, .5, 0) against p = (.1, .2, .3, .2, .2): -(.5 log .3 + .5 log .2) = .5 * 1.20397 + .5 * 1.60944
  p = jnp.array([.1, .2, .3, .2, .2])
  loss = losses.categorical_critic_loss(jnp.log(p), 0.5, 1.0, jnp.log(jnp.array([1e-30, 1e-30, 1, 1e-30, 1e-30])),
                                        ATOMS)
  np.testing.assert_allclose(loss, 1.406705, rtol=1e-5)


def test_clipped_target_mass():
  probs = jnp.array([.1, .2, .3, .2, .2])
  # r = 1.5, d = 1: shifted atoms -.5, .5, 1.5, 2.5, 3.5 -> the last two (.2 + .2) fall above vmax = 2
  low, high = losses.clipped_target_mass(1.5, 1.0, probs, ATOMS)
  assert float(low) == pytest.approx(0.0) and float(high) == pytest.approx(0.4)


def test_pessimistic_probs_by_hand():
  # CDFs of (.1, .2, .3, .2, .2) and (.3, .1, .1, .1, .4): (.1, .3, .6, .8, 1) and (.3, .4, .5, .6, 1); their pointwise
  # maximum (.3, .4, .6, .8, 1) is the CDF of (.3, .1, .2, .2, .2). Its quantiles are the lower of the two at every
  # level: the median (CDF first >= .5) is atom 0 under the first, -1 under the second, -1 here.
  p = jnp.array([[.1, .2, .3, .2, .2], [.3, .1, .1, .1, .4]])
  np.testing.assert_allclose(losses.pessimistic_probs(p), [.3, .1, .2, .2, .2], atol=1e-6)
  np.testing.assert_allclose(losses.pessimistic_probs(p[:1]), p[0], atol=1e-6)  # one critic: itself


def test_twin_critic_loss_by_hand():
  # Target critics (0, 0, 1, 0, 0) and (0, .5, 0, .5, 0): CDFs (0, 0, 1, 1, 1) and (0, .5, .5, 1, 1), maximum
  # (0, .5, 1, 1, 1): the pessimistic target is (0, .5, .5, 0, 0) (mass .5 at -1 and .5 at 0). With r = .5, d = 1 the
  # atoms move to -.5 and .5, each halfway between two atoms: (0, .25, .5, .25, 0). Each online critic's loss is the
  # cross-entropy against it; summed over the two.
  target = np.array([0, .25, .5, .25, 0])
  p1, p2 = jnp.array([.1, .2, .3, .2, .2]), jnp.array([.2, .2, .2, .2, .2])
  logits_t = jnp.log(jnp.maximum(jnp.array([[0, 0, 1, 0, 0], [0, .5, 0, .5, 0]], jnp.float32), 1e-30))
  loss = losses.categorical_twin_critic_loss(jnp.log(jnp.stack([p1, p2])), 0.5, 1.0, logits_t, ATOMS)
  expected = -np.sum(target * np.log(p1)) - np.sum(target * np.log(p2))
  np.testing.assert_allclose(loss, expected, rtol=1e-5)


def test_twin_critic_networks_pool_their_mixture():
  """Two critics: critic_heads gives both distributions, critic_apply the logits of their equal-weight mixture; one
  critic keeps the parameter names of checkpoints from before the option."""
  spec = agent_testing.fake_spec(obs_dim=3, act_dim=2)
  nets = make_networks(spec, dataclasses.replace(TINY, num_critics=2))
  params = nets.critic_init(jax.random.PRNGKey(0))
  o, a = jnp.ones((4, 3)), jnp.zeros((4, 2))
  heads = nets.critic_heads(params, o, a)
  assert heads.shape == (4, 2, 11)
  mixture = jnp.mean(jax.nn.softmax(heads), axis=-2)
  np.testing.assert_allclose(jax.nn.softmax(nets.critic_apply(params, o, a)), mixture, atol=1e-6)
  one = make_networks(spec, TINY).critic_init(jax.random.PRNGKey(0))
  assert set(one) == {k for k in params if not k.startswith(("critic_torso_1", "critic_head_1"))}
  assert set(params) - set(one)


def test_suggest_support():
  assert suggest_support(0.0, 1.0, 0.99) == pytest.approx((-50.0, 150.0))  # returns in [0, 100], margin 50
  with pytest.raises(ValueError):
    suggest_support(discount=1.0)


TINY = D4PGConfig(policy_hidden_sizes=(16, 16), critic_hidden_sizes=(16, 16), num_atoms=11, vmin=-10.0, vmax=10.0,
                  batch_size=8, target_update_period=2)


def _learner(config=TINY, spec_name="neutral", seed=0):
  spec = agent_testing.fake_spec()
  builder = D4PGBuilder(config)
  return builder.make_learner(spec, risk.parse(spec_name), seed, agent_testing.batch_sampler(spec, config.batch_size))


def test_learner_step_is_finite_changes_params_and_traces_once():
  learner = _learner()
  before = jax.tree_util.tree_map(np.array, learner.state)
  for _ in range(5):
    metrics = learner.step()
  for key in ("critic_loss", "actor_loss", "q_mean", "q_risk", "critic_grad_norm", "policy_grad_norm",
              "clipped_low", "clipped_high"):
    assert np.isfinite(float(metrics[key])), key
  for a, b in zip(jax.tree_util.tree_leaves(before.critic_params), jax.tree_util.tree_leaves(learner.state.critic_params)):
    assert not np.allclose(a, b)
  assert int(learner.state.steps) == 5
  assert learner._update._cache_size() == 1  # one trace for all steps
  # Periodic target updates (period 2): after 5 steps the target equals the online params of step 4.
  assert not jax.tree_util.tree_all(jax.tree_util.tree_map(
      lambda x, y: bool(np.allclose(x, y)), learner.state.critic_params, learner.state.target_critic_params))


def test_same_seed_same_parameters():
  a, b = _learner(seed=3), _learner(seed=3)
  for _ in range(4):
    a.step()
    b.step()
  for x, y in zip(jax.tree_util.tree_leaves(a.state), jax.tree_util.tree_leaves(b.state)):
    np.testing.assert_array_equal(x, y)


def test_actor_gradient_uses_the_risk_measure():
  spec = agent_testing.fake_spec()
  networks = make_networks(spec, TINY)
  key = jax.random.PRNGKey(0)
  policy_params = networks.policy_init(key)
  critic_params = networks.critic_init(jax.random.PRNGKey(1))
  # Skew the critic: a large bias on the lowest atom gives a left tail.
  critic_params = jax.tree_util.tree_map(lambda x: x, critic_params)
  head = critic_params["critic_head"]
  critic_params["critic_head"] = {"w": head["w"] * 5.0, "b": head["b"].at[0].add(2.0)}
  o = agent_testing.random_transitions(spec, 16).observation
  grads = {}
  for spec_name in ("neutral", "cvar0.1"):
    actor = losses.make_losses(networks, TINY, risk.parse(spec_name)).actor
    grads[spec_name] = jax.grad(lambda p: actor(p, critic_params, o)[0])(policy_params)
  diff = jax.tree_util.tree_map(lambda x, y: float(jnp.max(jnp.abs(x - y))), grads["neutral"], grads["cvar0.1"])
  assert max(jax.tree_util.tree_leaves(diff)) > 1e-6


def test_save_restore_round_trip():
  a = _learner()
  a.step()
  saved = a.save()
  b = _learner(seed=9)
  b.restore(saved)
  for x, y in zip(jax.tree_util.tree_leaves(a.state), jax.tree_util.tree_leaves(b.state)):
    np.testing.assert_array_equal(x, y)
  wrong = _learner(D4PGConfig(policy_hidden_sizes=(8,), critic_hidden_sizes=(16, 16), num_atoms=11, vmin=-10.0,
                              vmax=10.0, batch_size=8))
  with pytest.raises(ValueError, match="does not match|shape"):
    wrong.restore(saved)


def test_layernorm_network_option():
  learner = _learner(D4PGConfig(**{**TINY.__dict__, "network": "layernorm_mlp"}))
  assert np.isfinite(float(learner.step()["critic_loss"]))
  with pytest.raises(ValueError, match="D4PGConfig.network = 'resnet' is not allowed"):
    _learner(D4PGConfig(**{**TINY.__dict__, "network": "resnet"}))


def test_twin_critic_learner_trains_both_critics():
  learner = _learner(dataclasses.replace(TINY, num_critics=2), "cvar0.25")
  before = jax.tree_util.tree_map(np.array, learner.state.critic_params)
  for _ in range(3):
    metrics = learner.step()
  assert all(np.isfinite(float(metrics[k])) for k in ("critic_loss", "actor_loss", "q_risk", "clipped_high"))
  for name in ("critic_head", "critic_head_1"):
    assert not np.allclose(before[name]["w"], learner.state.critic_params[name]["w"]), name


def test_warns_when_the_target_keeps_falling_off_the_support(caplog):
  # Rewards in [0, 1] on a support of [-0.1, 0.1]: most of every target lies above vmax.
  narrow = D4PGConfig(**{**TINY.__dict__, "vmin": -0.1, "vmax": 0.1})
  learner = _learner(narrow)
  with caplog.at_level("WARNING"):
    for _ in range(500):
      metrics = learner.step()
  assert float(metrics["clipped_high"]) > 0.5
  assert any("outside the support" in r.getMessage() for r in caplog.records)
