"""The shared building blocks: the ELU of Acme's layer-normalised MLP and the dense layer's weight gradient."""
import haiku as hk
import jax
import jax.numpy as jnp
import numpy as np

from sdpg_control.networks import linear, mlp


def test_elu_equals_jax_elu_values_and_gradients():
  # Around 0 (where exp(x) - 1 and expm1(x) round differently), both tails, exactly 0 and a large positive value.
  x = jnp.concatenate([jnp.linspace(-20.0, 20.0, 4001), jnp.array([0.0, -1e-8, 1e-8, 100.0, -100.0])])
  np.testing.assert_allclose(mlp.elu(x), jax.nn.elu(x), rtol=0, atol=2e-7)
  grad = jax.vmap(jax.grad(mlp.elu))(x)
  np.testing.assert_allclose(grad, jax.vmap(jax.grad(jax.nn.elu))(x), rtol=1e-6, atol=1e-7)
  # By hand: elu(-1) = e^-1 - 1 = -0.632121, its slope e^-1 = 0.367879; elu(2) = 2 with slope 1; slope 1 at 0 (the
  # negative side's limit, as jax.nn.elu).
  np.testing.assert_allclose(mlp.elu(jnp.array([-1.0, 2.0])), [-0.632121, 2.0], rtol=1e-5)
  np.testing.assert_allclose(jax.vmap(jax.grad(mlp.elu))(jnp.array([-1.0, 2.0, 0.0])), [0.367879, 1.0, 1.0], rtol=1e-5)
  assert bool(jnp.all(jnp.isfinite(jax.grad(lambda x: jnp.sum(mlp.elu(x)))(jnp.array([1e4, -1e4])))))


def test_matmul_equals_jnp_dot_values_and_gradients():
  # Leading axes [2, 3] are flattened for the weight gradient; a [2, 3, 5] @ [5, 4] product by hand is jnp.dot's.
  rng = np.random.default_rng(0)
  x = jnp.asarray(rng.normal(size=(2, 3, 5)), jnp.float32)
  w = jnp.asarray(rng.normal(size=(5, 4)), jnp.float32)
  c = jnp.asarray(rng.normal(size=(2, 3, 4)), jnp.float32)   # a cotangent that is not all ones
  np.testing.assert_array_equal(linear.matmul(x, w), jnp.dot(x, w))
  ours = jax.grad(lambda x, w: jnp.sum(c * linear.matmul(x, w)), (0, 1))(x, w)
  ref = jax.grad(lambda x, w: jnp.sum(c * jnp.dot(x, w)), (0, 1))(x, w)
  for a, b in zip(ours, ref):
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6)
  # d/dw of sum(c * x @ w) is sum_n x[n]^T c[n]: check one entry by hand against the flattened sums.
  np.testing.assert_allclose(ours[1][2, 1], float(jnp.sum(x[..., 2] * c[..., 1])), rtol=1e-6)


def test_linear_has_hk_linears_parameters_and_gradients():
  o = jnp.asarray(np.random.default_rng(1).normal(size=(7, 5)), jnp.float32)

  def net(layer):
    return hk.without_apply_rng(hk.transform(lambda o: layer(3, name="head")(jnp.tanh(layer(16)(o)))))

  ours, ref = net(linear.Linear), net(hk.Linear)
  p = ours.init(jax.random.PRNGKey(0), o)
  p_ref = ref.init(jax.random.PRNGKey(0), o)
  assert jax.tree_util.tree_structure(p) == jax.tree_util.tree_structure(p_ref)   # names: linear/{w,b}, head/{w,b}
  jax.tree_util.tree_map(np.testing.assert_array_equal, p, p_ref)                 # the same initial values
  np.testing.assert_allclose(ours.apply(p, o), ref.apply(p, o), rtol=1e-6, atol=1e-6)
  g = jax.grad(lambda p: jnp.sum(ours.apply(p, o) ** 2))(p)
  g_ref = jax.grad(lambda p: jnp.sum(ref.apply(p, o) ** 2))(p)
  jax.tree_util.tree_map(lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6), g, g_ref)
