"""The shared torsos: the ELU of Acme's layer-normalised MLP."""
import jax
import jax.numpy as jnp
import numpy as np

from sdpg_control.networks import mlp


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
