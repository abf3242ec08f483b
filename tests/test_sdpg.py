import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
import rlax

import risk
from agents.sdpg import SDPGBuilder, SDPGConfig, generate_return_samples
from agents.sdpg import losses, networks as networks_lib
from agents.sdpg.learning import NoiseSampler
from sdpg_control.testing import agents as agent_testing


def test_loss_by_hand_n3():
  # generated z = (2, 0, 1) -> sorted (0, 1, 2) with tau_hat = 1/6, 1/2, 5/6; targets (.5, 1.5, 3); Huber zeta = 1.
  # z=0, tau=1/6: u = .5, 1.5, 3 (all >= 0, weight 1/6); Huber .125, 1.0, 2.5 -> 3.625 / 6 = .604167
  # z=1, tau=1/2: u = -.5, .5, 2 (weight .5 each); Huber .125, .125, 1.5 -> 1.75 * .5 = .875
  # z=2, tau=5/6: u = -1.5, -.5, 1 (weights 1/6, 1/6, 5/6); Huber 1.0, .125, .5 -> .166667 + .020833 + .416667 = .604167
  # sum 2.083333 / (n m = 9) = .231481 (the paper's 1/n^2; rlax's convention would give 3x this)
  z = jnp.array([2.0, 0.0, 1.0])
  target = jnp.array([0.5, 1.5, 3.0])
  np.testing.assert_allclose(losses.sample_quantile_huber_loss(z, target, 1.0), 0.231481, rtol=1e-5)
  np.testing.assert_allclose(losses.quantile_huber_loss(z[None], target[None], 1.0)[0], 0.231481, rtol=1e-5)


def test_fused_loss_equals_reference_and_its_gradient():
  key1, key2 = jax.random.split(jax.random.PRNGKey(0))
  z = 3 * jax.random.normal(key1, (8, 51))
  target = 3 * jax.random.normal(key2, (8, 51)) + 1
  reference = lambda z: jnp.mean(jax.vmap(losses.sample_quantile_huber_loss, (0, 0, None))(z, target, 1.0))
  fused = lambda z: jnp.mean(losses.quantile_huber_loss(z, target, 1.0))
  np.testing.assert_allclose(fused(z), reference(z), rtol=1e-5)
  np.testing.assert_allclose(jax.grad(fused)(z), jax.grad(reference)(z), rtol=1e-4, atol=1e-8)


def test_loss_ignores_the_order_of_generated_samples():
  z = jax.random.normal(jax.random.PRNGKey(1), (4, 11))
  target = jax.random.normal(jax.random.PRNGKey(2), (4, 11))
  perm = jax.random.permutation(jax.random.PRNGKey(3), 11)
  np.testing.assert_allclose(losses.quantile_huber_loss(z[:, perm], target, 1.0),
                             losses.quantile_huber_loss(z, target, 1.0), rtol=1e-6)
  # The i-th smallest sample is the one weighted by tau_hat_i: moving the largest sample up costs weight 1 - tau_N.
  g = jax.grad(lambda z: jnp.sum(losses.quantile_huber_loss(z, target + 100.0, 1.0)))(z)
  order = jnp.argsort(z, axis=-1)
  ranked = jnp.take_along_axis(g, order, axis=-1)
  assert bool(jnp.all(jnp.diff(ranked, axis=-1) < 0))  # targets far above: grad -tau_hat_i / n, steeper with rank


def test_loss_at_levels_by_hand_and_against_rlax():
  # z = (0, 1) at their own levels tau = (.25, .5) (not the ranks' 1/4, 3/4); one target 2; Huber zeta = 1.
  # z=0: u = 2 >= 0, weight .25, Huber 1 * (2 - .5) = 1.5 -> .375;  z=1: u = 1, weight .5, Huber .5 -> .25
  # (.375 + .25) / (n m = 2) = .3125; at the ranks' levels z=1 would weigh .75: (.375 + .375) / 2 = .375.
  z, tau, target = jnp.array([[0.0, 1.0]]), jnp.array([[0.25, 0.5]]), jnp.array([[2.0]])
  np.testing.assert_allclose(losses.quantile_huber_loss_at_levels(z, tau, target, 1.0)[0], 0.3125, rtol=1e-6)
  np.testing.assert_allclose(losses.quantile_huber_loss(z, target, 1.0)[0], 0.375, rtol=1e-6)
  # Any sizes: equal to rlax's loss (sum over the generated samples, mean over the targets) / n, gradient included.
  key1, key2, key3 = jax.random.split(jax.random.PRNGKey(4), 3)
  z = 3 * jax.random.normal(key1, (6, 51))
  tau = losses.noise_levels(jax.random.normal(key2, (6, 51, 1)))
  target = 3 * jax.random.normal(key3, (6, 40)) + 1
  reference = lambda z: jnp.mean(jax.vmap(rlax.quantile_regression_loss, (0, 0, 0, None))(z, tau, target, 1.0)) / 51
  fused = lambda z: jnp.mean(losses.quantile_huber_loss_at_levels(z, tau, target, 1.0))
  np.testing.assert_allclose(fused(z), reference(z), rtol=1e-5)
  np.testing.assert_allclose(jax.grad(fused)(z), jax.grad(reference)(z), rtol=1e-4, atol=1e-8)


def test_rank_levels_pull_the_true_quantile_function_towards_the_middle_noise_levels_do_not():
  # The return law U(0, 1) (m = 1000 targets on a grid) and a generator that already is its quantile function:
  # z = F^-1(Phi(q)) = Phi(q). With zeta small the Huber loss is the check loss, whose gradient for one sample is
  # (zeta / n) (F(z) - tau). At its own level tau = Phi(q) = F(z): 0, so the true law is a fixed point. At its rank's
  # level: a sample at level u has rank 1 + (n - 1) u on average among n, so E[tau_hat | u] = 1/(2n) + (1 - 1/n) u and
  # E[F(z) - tau_hat | u] = (u - 1/2) / n: for the samples below level 0.1 (mean level about .05) about
  # (.05 - .5) / 11 = -.041 with n = 11: gradient descent raises the low tail (and lowers the high one).
  n, zeta = 11, 1e-4
  q = jax.random.normal(jax.random.PRNGKey(5), (1000, n, 1))
  z = losses.noise_levels(q)                                                  # [B, n] = Phi(q)
  target = jnp.broadcast_to((jnp.arange(1000) + 0.5) / 1000, (1000, 1000))
  g_noise = jax.grad(lambda z: jnp.sum(losses.quantile_huber_loss_at_levels(z, z, target, zeta)))(z) * n / zeta
  g_rank = jax.grad(lambda z: jnp.sum(losses.quantile_huber_loss(z, target, zeta)))(z) * n / zeta
  low, high = z < 0.1, z > 0.9
  assert float(jnp.max(jnp.abs(g_noise))) < 2e-3                              # the grid's F is exact to 1 / 2000
  np.testing.assert_allclose(float(jnp.mean(g_rank[low])), (float(jnp.mean(z[low])) - 0.5) / n, atol=0.006)
  np.testing.assert_allclose(float(jnp.mean(g_rank[high])), (float(jnp.mean(z[high])) - 0.5) / n, atol=0.006)
  assert float(jnp.mean(g_rank[low])) < -0.03 and float(jnp.mean(g_rank[high])) > 0.03


def test_critic_at_noise_levels_regresses_each_sample_at_its_own_noise_level():
  spec = agent_testing.fake_spec()
  config = SDPGConfig(**{**TINY.__dict__, "num_critics": 2, "quantile_levels": "noise"})
  nets = networks_lib.make_networks(spec, config)
  pp, cp = nets.policy_init(jax.random.PRNGKey(0)), nets.critic_init(jax.random.PRNGKey(1))
  batch = agent_testing.random_transitions(spec, 8)
  q_tm1, q_t = jax.random.normal(jax.random.PRNGKey(2), (2, 8, config.num_samples, 1))
  loss, _ = losses.make_losses(nets, config, risk.parse("neutral")).critic(cp, cp, pp, batch, q_tm1, q_t)
  z_t = nets.critic_apply(cp, batch.next_observation, nets.policy_apply(pp, batch.next_observation), q_t)
  target = batch.reward[:, None] + batch.discount[:, None] * losses.clipped_target_samples(z_t, 2)
  z_tm1 = losses.split_generators(nets.critic_apply(cp, batch.observation, batch.action, q_tm1), 2)
  tau = jax.scipy.special.ndtr(q_tm1[..., 0])
  expected = sum(jnp.mean(losses.quantile_huber_loss_at_levels(z_k, tau, target, 1.0)) for z_k in z_tm1)
  np.testing.assert_allclose(loss, expected, rtol=1e-5)
  ranked = sum(jnp.mean(losses.quantile_huber_loss(z_k, target, 1.0)) for z_k in z_tm1)
  assert abs(float(loss) - float(ranked)) > 1e-4 * abs(float(ranked))
  with pytest.raises(ValueError, match="noise_dim = 1 when quantile_levels = 'noise'"):
    SDPGConfig(**{**TINY.__dict__, "quantile_levels": "noise", "noise_dim": 2})
  with pytest.raises(ValueError, match="quantile_levels"):
    SDPGConfig(**{**TINY.__dict__, "quantile_levels": "sorted"})


@pytest.mark.parametrize("dqda_clipping", [None, 1.0])
def test_actor_at_distorted_levels_reads_the_generator_at_the_measures_levels(dqda_clipping):
  spec = agent_testing.fake_spec()
  config = SDPGConfig(**{**TINY.__dict__, "quantile_levels": "noise", "actor_levels": "distorted",
                         "dqda_clipping": dqda_clipping, "pre_tanh_penalty": 0.0})
  nets = networks_lib.make_networks(spec, config)
  pp, cp = nets.policy_init(jax.random.PRNGKey(0)), nets.critic_init(jax.random.PRNGKey(1))
  o = agent_testing.random_transitions(spec, 8).observation
  q = jax.random.normal(jax.random.PRNGKey(2), (8, config.num_samples, 1))
  # CVaR-0.1: q' = Phi^-1(0.1 Phi(q)); q = 0 -> Phi^-1(0.05) = -1.6449, every q' below Phi^-1(0.1) = -1.2816.
  q_cvar = losses.distorted_noise(risk.parse("cvar0.1"), q, o)
  assert float(losses.distorted_noise(risk.parse("cvar0.1"), jnp.zeros((1, 1, 1)), o[:1])[0, 0, 0]) == \
      pytest.approx(-1.64485, abs=1e-4)
  assert float(jnp.max(q_cvar)) < -1.2815
  # Wang(eta): the level shift is a shift of the noise, q' = q + eta (to the level clip's precision).
  np.testing.assert_allclose(losses.distorted_noise(risk.parse("wang-0.75"), q, o), q - 0.75, atol=2e-4)
  loss, aux = losses.make_losses(nets, config, risk.parse("cvar0.1")).actor(pp, cp, o, q)
  a = nets.policy_apply(pp, o)
  rho = lambda a: jnp.mean(nets.critic_apply(cp, o, a, q_cvar), axis=-1)       # [B]: the mean at the tail's noise
  np.testing.assert_allclose(aux["q_risk"], jnp.mean(rho(a)), rtol=1e-5)
  np.testing.assert_allclose(aux["q_mean"], aux["q_risk"], rtol=1e-5)
  # Its policy gradient is the DPG chain rule through rho (dqda_clipping 1.0: each row's dqda clipped to norm 1).
  dqda = jax.grad(lambda a: jnp.sum(rho(a)))(a)
  if dqda_clipping is not None:
    dqda = dqda * jnp.minimum(1.0, dqda_clipping / jnp.linalg.norm(dqda, axis=-1, keepdims=True))
  expected = jax.grad(lambda p: -jnp.mean(jnp.sum(nets.policy_apply(p, o) * jax.lax.stop_gradient(dqda), -1)))(pp)
  got = jax.grad(lambda p: losses.make_losses(nets, config, risk.parse("cvar0.1")).actor(p, cp, o, q)[0])(pp)
  for name in got:
    for leaf in got[name]:
      np.testing.assert_allclose(got[name][leaf], expected[name][leaf], rtol=1e-4, atol=1e-7, err_msg=name)
  risk_grad, _ = losses.make_losses(nets, config, risk.parse("cvar0.1")).action_gradients(pp, cp, o, q)
  np.testing.assert_allclose(risk_grad, jax.grad(lambda a: jnp.sum(rho(a)))(a), rtol=1e-5, atol=1e-7)
  with pytest.raises(ValueError, match="needs a distorted expectation as the risk measure.*meanstd0.5"):
    losses.make_losses(nets, config, risk.parse("meanstd0.5"))
  with pytest.raises(ValueError, match="quantile_levels = 'noise' when actor_levels = 'distorted'"):
    SDPGConfig(**{**TINY.__dict__, "actor_levels": "distorted"})


def test_distorted_noise_of_a_conditioned_actor_takes_each_rows_level():
  # cvar:0.05..1 fed linearly: the observation's last component -1 is level 0.05, +1 is level 1. At q = 0 (level
  # 0.5): Phi^-1(0.05 * 0.5) = Phi^-1(0.025) = -1.95996, and Phi^-1(1 * 0.5) = 0.
  from sdpg_control import conditioning
  measure = conditioning.encoded(risk.parse("cvar:0.05..1"))
  o = jnp.array([[0.3, -1.0], [0.3, 1.0]])
  q = losses.distorted_noise(measure, jnp.zeros((2, 3, 1)), o)
  np.testing.assert_allclose(q[..., 0], [[-1.95996] * 3, [0.0] * 3], atol=1e-4)


@pytest.mark.parametrize("b, n, d, h, unroll", [(16, 51, 1, 64, 1), (13, 7, 3, 20, 1), (5, 9, 1, 12, 1),
                                                (40, 9, 1, 12, 2), (40, 9, 1, 12, True)])
def test_chunked_head_equals_autodiff_reference_values_and_gradients(b, n, d, h, unroll, monkeypatch):
  # 16 = two chunks of 8; 13 and 5 are not multiples of the chunk (padded rows must not leak into values or grads).
  # 40 = five chunks: two per loop iteration leaves a remainder of one; True writes all five out.
  assert networks_lib.HEAD_CHUNK == 8
  monkeypatch.setattr(networks_lib, "HEAD_UNROLL", unroll)
  keys = jax.random.split(jax.random.PRNGKey(b), 5)
  base = jax.random.normal(keys[0], (b, h))
  w_q = jax.random.normal(keys[1], (d, h)).at[:, :3].set(0.0)  # include units that ignore the noise
  w_out = jax.random.normal(keys[2], (h,))
  q = jax.random.normal(keys[3], (b, n, d))
  g = jax.random.normal(keys[4], (b, n))
  ref = lambda base, w_q, w_out, b_out: networks_lib.generator_head_reference(base, q, w_q, w_out, b_out)
  fast = lambda base, w_q, w_out, b_out: networks_lib.generator_head(base, q, w_q, w_out, b_out)
  np.testing.assert_allclose(fast(base, w_q, w_out, 0.7), ref(base, w_q, w_out, 0.7), rtol=1e-5, atol=1e-5)
  want = jax.grad(lambda *a: jnp.sum(g * ref(*a)), argnums=(0, 1, 2, 3))(base, w_q, w_out, 0.7)
  got = jax.grad(lambda *a: jnp.sum(g * fast(*a)), argnums=(0, 1, 2, 3))(base, w_q, w_out, 0.7)
  for x, y in zip(got, want):
    np.testing.assert_allclose(x, y, rtol=1e-4, atol=1e-4)


TINY = SDPGConfig(policy_hidden_sizes=(16, 16), critic_hidden_sizes=(16, 12), num_samples=7, batch_size=8)


def test_generator_samples_depend_on_noise_one_sample_per_noise_value():
  spec = agent_testing.fake_spec()
  nets = networks_lib.make_networks(spec, TINY)
  params = nets.critic_init(jax.random.PRNGKey(0))
  batch = agent_testing.random_transitions(spec, 4)
  q1 = jax.random.normal(jax.random.PRNGKey(1), (4, 7, 1))
  q2 = jax.random.normal(jax.random.PRNGKey(2), (4, 7, 1))
  z1 = nets.critic_apply(params, batch.observation, batch.action, q1)
  assert not np.allclose(z1, nets.critic_apply(params, batch.observation, batch.action, q2))
  # Sample j is a function of noise value j alone: permuting the noise permutes each generator's samples the same
  # way (z is [B, K n], generator k's samples in columns k n .. (k + 1) n - 1).
  perm = np.array([3, 0, 6, 1, 5, 2, 4])
  k = TINY.num_critics
  expected = np.asarray(z1).reshape(4, k, 7)[:, :, perm].reshape(4, k * 7)
  np.testing.assert_allclose(nets.critic_apply(params, batch.observation, batch.action, q1[:, perm]), expected,
                             rtol=1e-5, atol=1e-6)


# Each network option away from TINY's (the recipe's) value at least once, orthogonal options combined so that each
# case is one compile (about 30 s in CI) that covers several code paths.
@pytest.mark.parametrize("overrides", [{}, {"noise_layer": 1, "noise_mode": "add", "normalization": "none"},
                                       {"action_layer": 2, "noise_dim": 3},
                                       {"action_layer": 2, "noise_layer": 1, "target_policy_noise": 0.2,
                                        "noise_features": 4},
                                       {"num_critics": 1, "noise_features": 8, "noise_mode": "add"},
                                       {"num_critics": 1, "noise_layer": 1, "noise_mode": "add", "value_scale": 10.0}])
def test_learner_step_finite_traces_once_and_deterministic(overrides):
  config = SDPGConfig(**{**TINY.__dict__, **overrides})
  spec = agent_testing.fake_spec()

  def make(seed):
    return SDPGBuilder(config).make_learner(spec, risk.parse("cvar0.25"), seed,
                                            agent_testing.batch_sampler(spec, config.batch_size))
  a, b = make(0), make(0)
  before = jax.tree_util.tree_map(np.array, a.state.critic_params)
  for _ in range(4):
    metrics = a.step()
    b.step()
  for key in ("critic_loss", "actor_loss", "q_mean", "q_risk", "z_std", "critic_grad_norm", "policy_grad_norm"):
    assert np.isfinite(float(metrics[key])), key
  assert a._update._cache_size() == 1
  for x, y in zip(jax.tree_util.tree_leaves(a.state), jax.tree_util.tree_leaves(b.state)):
    np.testing.assert_array_equal(x, y)
  changed = [not np.allclose(x, y) for x, y in zip(jax.tree_util.tree_leaves(before),
                                                   jax.tree_util.tree_leaves(a.state.critic_params))]
  assert all(changed)


def test_actor_gradient_uses_the_risk_measure():
  spec = agent_testing.fake_spec()
  nets = networks_lib.make_networks(spec, TINY)
  policy_params = nets.policy_init(jax.random.PRNGKey(0))
  critic_params = nets.critic_init(jax.random.PRNGKey(1))
  # Skew the generator: a large weight on the noise makes the spread (and the tail) depend on the action.
  for module in critic_params.values():  # each generator's ("~" with one, "generator_k" with K)
    if "critic_2q_w" in module:
      module["critic_2q_w"] = module["critic_2q_w"] * 10.0
  o = agent_testing.random_transitions(spec, 16).observation
  q = jax.random.normal(jax.random.PRNGKey(2), (16, 7, 1))
  grads = {}
  for name in ("neutral", "cvar0.1"):
    actor = losses.make_losses(nets, TINY, risk.parse(name)).actor
    grads[name] = jax.grad(lambda p: actor(p, critic_params, o, q)[0])(policy_params)
  diff = jax.tree_util.tree_map(lambda x, y: float(jnp.max(jnp.abs(x - y))), grads["neutral"], grads["cvar0.1"])
  assert max(jax.tree_util.tree_leaves(diff)) > 1e-6


def test_arbitrary_resolution_and_noise_sampler():
  spec = agent_testing.fake_spec()
  nets = networks_lib.make_networks(spec, TINY)
  params = nets.critic_init(jax.random.PRNGKey(0))
  batch = agent_testing.random_transitions(spec, 3)
  z = generate_return_samples(nets, params, batch.observation, batch.action, seed=0, num_samples=200)
  # 200 samples from each of the K generators, pooled and sorted
  assert z.shape == (3, 200 * TINY.num_critics) and bool(jnp.all(jnp.diff(z, axis=-1) >= 0))
  sampler = NoiseSampler(0, 4, 9, 1)
  q = sampler()
  assert q.shape == (3, 4, 9, 1) and q.dtype == np.float32
  state = sampler.save()
  nxt = sampler()
  sampler.restore(state)
  np.testing.assert_array_equal(sampler(), nxt)


def test_save_restore_round_trip():
  spec = agent_testing.fake_spec()
  batch = agent_testing.random_transitions(spec, TINY.batch_size)
  make = lambda seed: SDPGBuilder(TINY).make_learner(spec, risk.parse("neutral"), seed, lambda: batch)
  a = make(0)
  a.step()
  b = make(5)
  b.restore(a.save())
  a.step()
  b.step()
  for x, y in zip(jax.tree_util.tree_leaves(a.state), jax.tree_util.tree_leaves(b.state)):
    np.testing.assert_array_equal(x, y)


def test_bad_config_values():
  for bad in ({"noise_layer": 3}, {"noise_mode": "mul"}, {"normalization": "batchnorm"}, {"num_samples": 0},
              {"critic_hidden_sizes": (4, 4, 4)}, {"target_update_tau": 0.0}, {"dqda_clipping": 0.0},
              {"noise_features": -1}):
    with pytest.raises(ValueError):
      SDPGConfig(**bad)
  with pytest.raises(ValueError, match="noise_dim = 1 when noise_features > 0"):
    SDPGConfig(noise_features=4, noise_dim=2)


def test_cosine_noise_features_by_hand():
  # q = 0 is the median, Phi(0) = 1/2: cos(pi k / 2) = 0, -1, 0, 1 for k = 1..4. q = 1.959964 is the 97.5% level:
  # cos(pi 0.975) = -cos(0.025 pi) = -0.996917, cos(2 pi 0.975) = cos(0.05 pi) = 0.987688.
  features = networks_lib.cosine_noise_features(jnp.array([[0.0], [1.959964]]), 4)
  np.testing.assert_allclose(features[0], [0.0, -1.0, 0.0, 1.0], atol=1e-6)
  np.testing.assert_allclose(features[1, :2], [-0.996917, 0.987688], atol=1e-5)
  # The critic with K features: a [K, H] noise map, and the samples still a function of their own noise alone.
  spec = agent_testing.fake_spec()
  config = SDPGConfig(**{**TINY.__dict__, "noise_features": 6})
  nets = networks_lib.make_networks(spec, config)
  params = nets.critic_init(jax.random.PRNGKey(0))
  shapes = {k: v.shape for module in params.values() for k, v in module.items() if k == "critic_2q_w"}
  assert shapes == {"critic_2q_w": (6, config.critic_hidden_sizes[1])}
  batch = agent_testing.random_transitions(spec, 2)
  q = jax.random.normal(jax.random.PRNGKey(1), (2, 5, 1))
  z = nets.critic_apply(params, batch.observation, batch.action, q)
  z_rev = nets.critic_apply(params, batch.observation, batch.action, q[:, ::-1])
  k = config.num_critics
  np.testing.assert_allclose(np.asarray(z_rev).reshape(2, k, 5), np.asarray(z).reshape(2, k, 5)[:, :, ::-1],
                             rtol=1e-5, atol=1e-6)


def test_dqda_clipping_option():
  # Unclipped (None, the paper) and a clip far above every action gradient give the same policy gradient; a tiny clip
  # scales each transition's d rho / d a down to that norm, so the gradient shrinks by orders of magnitude.
  spec = agent_testing.fake_spec()
  nets = networks_lib.make_networks(spec, TINY)
  policy_params = nets.policy_init(jax.random.PRNGKey(0))
  critic_params = nets.critic_init(jax.random.PRNGKey(1))
  o = agent_testing.random_transitions(spec, 16).observation
  q = jax.random.normal(jax.random.PRNGKey(2), (16, 7, 1))
  grads = {}
  for clip in (None, 1e6, 1e-6):
    config = SDPGConfig(**{**TINY.__dict__, "dqda_clipping": clip})
    actor = losses.make_losses(nets, config, risk.parse("cvar0.25")).actor
    grads[clip] = jax.grad(lambda p: actor(p, critic_params, o, q)[0])(policy_params)
  norm = lambda g: float(optax.tree.norm(g))
  for x, y in zip(jax.tree_util.tree_leaves(grads[1e6]), jax.tree_util.tree_leaves(grads[None])):
    np.testing.assert_allclose(x, y, rtol=1e-4, atol=1e-7)
  assert norm(grads[1e-6]) < 1e-3 * norm(grads[None])


def test_smoothed_target_action_by_hand():
  # sigma eps = 0.2 * (1, -5, 0.5) = (0.2, -1.0, 0.1) -> clipped to +-0.5: (0.2, -0.5, 0.1);
  # a + noise = (0.9 + 0.2, -0.2 - 0.5, 0 + 0.1) = (1.1, -0.7, 0.1) -> clipped to [-1, 1]: (1.0, -0.7, 0.1)
  a_t = jnp.array([0.9, -0.2, 0.0])
  eps = jnp.array([1.0, -5.0, 0.5])
  np.testing.assert_allclose(losses.smoothed_target_action(a_t, eps, 0.2, 0.5), [1.0, -0.7, 0.1], rtol=1e-6)


def test_target_policy_smoothing_moves_only_the_target_action():
  spec = agent_testing.fake_spec()
  # one generator, so that the target is the generator's own samples (the twin's clipped target: its own test)
  config = SDPGConfig(**{**TINY.__dict__, "target_policy_noise": 0.3, "target_noise_clip": 0.4, "num_critics": 1})
  nets = networks_lib.make_networks(spec, config)
  pp, cp = nets.policy_init(jax.random.PRNGKey(0)), nets.critic_init(jax.random.PRNGKey(1))
  batch = agent_testing.random_transitions(spec, 8)
  q_tm1, q_t = jax.random.normal(jax.random.PRNGKey(2), (2, 8, 7, 1))
  eps = jax.random.normal(jax.random.PRNGKey(3), (8, spec.act_dim))
  critic = losses.make_losses(nets, config, risk.parse("neutral")).critic
  smoothed, _ = critic(cp, cp, pp, batch, q_tm1, q_t, eps)
  plain, _ = critic(cp, cp, pp, batch, q_tm1, q_t, None)
  a_t = jnp.clip(nets.policy_apply(pp, batch.next_observation) + jnp.clip(0.3 * eps, -0.4, 0.4), -1.0, 1.0)
  target = batch.reward[:, None] + batch.discount[:, None] * nets.critic_apply(cp, batch.next_observation, a_t, q_t)
  z_tm1 = nets.critic_apply(cp, batch.observation, batch.action, q_tm1)
  np.testing.assert_allclose(smoothed, jnp.mean(losses.quantile_huber_loss(z_tm1, target, 1.0)), rtol=1e-5)
  assert abs(float(smoothed) - float(plain)) > 1e-6


def test_smoothing_noise_is_drawn_only_when_on():
  spec = agent_testing.fake_spec()
  for noise, expect in ((0.0, None), (0.2, (8, spec.act_dim))):
    config = SDPGConfig(**{**TINY.__dict__, "target_policy_noise": noise})
    learner = SDPGBuilder(config).make_learner(spec, risk.parse("neutral"), 0,
                                               agent_testing.batch_sampler(spec, config.batch_size))
    eps = learner._sample().target_action_noise
    assert (eps is None) if expect is None else (eps.shape == expect)
  # Off, the generator noise stream is the one a sampler without smoothing draws.
  sampler = NoiseSampler(1, 8, 7, 1, spec.act_dim)
  config = SDPGConfig(**{**TINY.__dict__, "target_policy_noise": 0.0})
  learner = SDPGBuilder(config).make_learner(spec, risk.parse("neutral"), 0,
                                             agent_testing.batch_sampler(spec, config.batch_size))
  np.testing.assert_array_equal(learner._sample().noise, sampler())


def test_clipped_target_samples_by_hand():
  # generator 1: (3, 1, 2) -> sorted (1, 2, 3); generator 2: (0, 5, 4) -> sorted (0, 4, 5);
  # rank by rank the smaller: (min(1, 0), min(2, 4), min(3, 5)) = (0, 2, 3)
  z_t = jnp.array([[3.0, 1.0, 2.0, 0.0, 5.0, 4.0]])
  np.testing.assert_allclose(losses.clipped_target_samples(z_t, 2), [[0.0, 2.0, 3.0]])
  np.testing.assert_array_equal(losses.clipped_target_samples(z_t, 1), z_t)  # one generator: unchanged
  np.testing.assert_array_equal(losses.split_generators(z_t, 2), [[[3.0, 1.0, 2.0]], [[0.0, 5.0, 4.0]]])


def test_truncated_mixture_target_by_hand():
  # TQC's truncation, K = 2 generators of n = 3, d = 1: the pooled (3, 1, 2, 0, 5, 4) sorted is (0, 1, 2, 3, 4, 5);
  # the K d = 2 largest (4, 5) dropped leaves K (n - d) = 4 samples (0, 1, 2, 3).
  z_t = jnp.array([[3.0, 1.0, 2.0, 0.0, 5.0, 4.0]])
  np.testing.assert_allclose(losses.clipped_target_samples(z_t, 2, drop=1), [[0.0, 1.0, 2.0, 3.0]])
  # One generator, d = 1: the same six read as one generator's n = 6, sorted (0, 1, 2, 3, 4, 5), its largest dropped.
  np.testing.assert_allclose(losses.clipped_target_samples(z_t, 1, drop=1), [[0.0, 1.0, 2.0, 3.0, 4.0]])
  # The critic loss takes the K (n - d) target samples: a tiny twin update with d = 2 of n = 7 runs and is finite.
  spec = agent_testing.fake_spec()
  config = SDPGConfig(**{**TINY.__dict__, "num_critics": 2, "target_drop": 2})
  learner = SDPGBuilder(config).make_learner(spec, risk.parse("neutral"), 0,
                                             agent_testing.batch_sampler(spec, config.batch_size))
  metrics = learner.step()
  assert np.isfinite(float(metrics["critic_loss"])), metrics
  with pytest.raises(ValueError, match="num_samples > target_drop"):
    SDPGConfig(**{**TINY.__dict__, "target_drop": TINY.num_samples})


def test_twin_generators_are_two_independent_critics_trained_on_the_clipped_target():
  spec = agent_testing.fake_spec()
  twin = SDPGConfig(**{**TINY.__dict__, "num_critics": 2})
  one = SDPGConfig(**{**TINY.__dict__, "num_critics": 1})
  nets, single = networks_lib.make_networks(spec, twin), networks_lib.make_networks(spec, one)
  pp, cp = nets.policy_init(jax.random.PRNGKey(0)), nets.critic_init(jax.random.PRNGKey(1))
  assert sorted({k.split("/")[0] for k in cp}) == ["generator_0", "generator_1"]
  # Each half of the output is one generator: the single-critic network applied to that generator's parameters.
  batch = agent_testing.random_transitions(spec, 8)
  q_tm1, q_t = jax.random.normal(jax.random.PRNGKey(2), (2, 8, 7, 1))
  z = nets.critic_apply(cp, batch.observation, batch.action, q_tm1)
  assert z.shape == (8, 14)
  halves, params = [], []
  for k in range(2):
    # "generator_k/critic_1" -> "critic_1"; "generator_k" (its parameters outside modules) -> "~", the root's
    params.append({("~" if name == f"generator_{k}" else name[len(f"generator_{k}/"):]): v
                   for name, v in cp.items() if name.split("/")[0] == f"generator_{k}"})
    halves.append(single.critic_apply(params[-1], batch.observation, batch.action, q_tm1))
  np.testing.assert_allclose(z, jnp.concatenate(halves, -1), rtol=1e-6)
  assert not np.allclose(halves[0], halves[1])
  # The two heads run as one (generator_head vmapped over the generators): its gradients, for the parameters and
  # for the action, are each generator's own (the action's: their sum).
  g = jax.random.normal(jax.random.PRNGKey(3), z.shape)
  fused = lambda p, a: jnp.sum(nets.critic_apply(p, batch.observation, a, q_tm1) * g)
  grad_p, grad_a = jax.grad(fused, argnums=(0, 1))(cp, batch.action)
  expected_a = 0.0
  for k in range(2):
    one = lambda p, a: jnp.sum(single.critic_apply(p, batch.observation, a, q_tm1) * g[:, 7 * k:7 * (k + 1)])
    grad_pk, grad_ak = jax.grad(one, argnums=(0, 1))(params[k], batch.action)
    expected_a = expected_a + grad_ak
    for name, leaves in grad_pk.items():
      full = f"generator_{k}" if name == "~" else f"generator_{k}/{name}"
      for leaf, value in leaves.items():
        np.testing.assert_allclose(grad_p[full][leaf], value, rtol=1e-5, atol=1e-6, err_msg=f"{full}/{leaf}")
  np.testing.assert_allclose(grad_a, expected_a, rtol=1e-5, atol=1e-6)
  # The loss: both generators regress on r + gamma * (rank-wise min of the target generators' samples), summed.
  loss, _ = losses.make_losses(nets, twin, risk.parse("neutral")).critic(cp, cp, pp, batch, q_tm1, q_t)
  z_t = nets.critic_apply(cp, batch.next_observation, nets.policy_apply(pp, batch.next_observation), q_t)
  clipped = jnp.minimum(jnp.sort(z_t[:, :7], -1), jnp.sort(z_t[:, 7:], -1))
  target = batch.reward[:, None] + batch.discount[:, None] * clipped
  expected = sum(jnp.mean(losses.quantile_huber_loss(h, target, 1.0)) for h in halves)
  np.testing.assert_allclose(loss, expected, rtol=1e-5)
  # The evaluation's return samples pool both generators: 2 n sorted samples.
  samples = generate_return_samples(nets, cp, batch.observation, batch.action, 0, 7)
  assert samples.shape == (8, 14) and bool(jnp.all(jnp.diff(samples, axis=-1) >= 0))


@pytest.mark.parametrize("dqda_clipping", [None, 1.0])
def test_actor_on_the_first_generator_reads_generator_0_alone(dqda_clipping):
  # TD3's actor reads its first critic only: actor_generators="first" must give the actor loss and its gradient
  # as if the critic were generator 0 alone (its first n columns), and "all" the pooled 2n samples.
  spec = agent_testing.fake_spec()
  base = {**TINY.__dict__, "num_critics": 2, "dqda_clipping": dqda_clipping}
  first, pooled = SDPGConfig(**{**base, "actor_generators": "first"}), SDPGConfig(**base)
  assert pooled.actor_generators == "all"
  nets = networks_lib.make_networks(spec, first)
  pp, cp = nets.policy_init(jax.random.PRNGKey(0)), nets.critic_init(jax.random.PRNGKey(1))
  batch = agent_testing.random_transitions(spec, 8)
  q = jax.random.normal(jax.random.PRNGKey(2), (8, 7, 1))
  a = nets.policy_apply(pp, batch.observation)
  z = nets.critic_apply(cp, batch.observation, a, q)                           # [8, 14]
  np.testing.assert_allclose(nets.critic_first_apply(cp, batch.observation, a, q), z[:, :7], rtol=1e-6)
  cvar = risk.parse("cvar0.3")
  for config, columns in ((first, slice(0, 7)), (pooled, slice(0, 14))):
    actor = losses.make_losses(nets, config, cvar).actor
    # the reference: -CVaR of the chosen samples, through the policy, without the saturation penalty (|u| < 3 here)
    reference = lambda p: -jnp.mean(cvar.from_samples(
        nets.critic_apply(cp, batch.observation, nets.policy_apply(p, batch.observation), q)[:, columns]))
    loss, aux = actor(pp, cp, batch.observation, q)
    np.testing.assert_allclose(aux["q_risk"], -reference(pp), rtol=1e-5)
    if dqda_clipping is None:
      np.testing.assert_allclose(loss, reference(pp), rtol=1e-5)
    if dqda_clipping is None:   # (with clipping each transition's d rho / d a is clipped first: not this gradient)
      got = jax.grad(lambda p: actor(p, cp, batch.observation, q)[0])(pp)
      for g1, g2 in zip(jax.tree.leaves(got), jax.tree.leaves(jax.grad(reference)(pp))):
        np.testing.assert_allclose(g1, g2, rtol=1e-4, atol=1e-6)
  if dqda_clipping is not None:  # the learner runs with it (once)
    learner = SDPGBuilder(first).make_learner(spec, risk.parse("neutral"), 0,
                                              agent_testing.batch_sampler(spec, first.batch_size))
    assert np.isfinite(float(learner.step()["actor_loss"]))
  with pytest.raises(ValueError, match="actor_generators"):
    SDPGConfig(**{**TINY.__dict__, "actor_generators": "second"})


def test_value_scale_multiplies_the_samples_of_the_same_parameters():
  # The same parameters (the scale is not in them): every sample of every generator is s times its s = 1 value.
  spec = agent_testing.fake_spec()
  plain = networks_lib.make_networks(spec, TINY)
  scaled = networks_lib.make_networks(spec, SDPGConfig(**{**TINY.__dict__, "value_scale": 25.0}))
  params = plain.critic_init(jax.random.PRNGKey(0))
  assert jax.tree_util.tree_structure(params) == jax.tree_util.tree_structure(scaled.critic_init(jax.random.PRNGKey(0)))
  batch = agent_testing.random_transitions(spec, 3)
  q = jax.random.normal(jax.random.PRNGKey(1), (3, 4, 1))
  np.testing.assert_allclose(scaled.critic_apply(params, batch.observation, batch.action, q),
                             25.0 * plain.critic_apply(params, batch.observation, batch.action, q), rtol=1e-6)
  np.testing.assert_allclose(scaled.critic_first_apply(params, batch.observation, batch.action, q),
                             25.0 * plain.critic_first_apply(params, batch.observation, batch.action, q), rtol=1e-6)
  with pytest.raises(ValueError):
    SDPGConfig(value_scale=0.0)
