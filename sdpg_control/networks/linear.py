"""A dense layer whose weight gradient runs on XLA:CPU's fast matmul path.

The weight gradient of ``y = x @ w`` is ``x^T @ g``, a product that contracts the batch axis of both operands.
XLA:CPU (jaxlib 0.10) hands the update's row-major products to YNNPACK but leaves this transposed one to its generic
dot, which ran D4PG's [256, 256] layers' gradients at 0.27 ms against 0.17 ms for their forward products
(``benchmarks/results/profile_update_d4pg_control_avx512.txt``: ``dot.5``, ``dot.2``). :func:`matmul` computes the same
gradient from ``x^T`` written out first (an optimisation barrier keeps XLA from folding the transpose back into the
product), so it becomes an ordinary row-major product. Forward and results are unchanged: the same sums, in another
kernel (tests/test_networks.py checks values and gradients against ``jnp.dot``).
"""
import haiku as hk
import jax
import jax.numpy as jnp
import numpy as np


@jax.custom_vjp
def matmul(x, w):
  """x [..., I] @ w [I, O] -> [..., O], as ``jnp.dot``; its gradient is formed as described in the module."""
  return jnp.dot(x, w)


def _matmul_fwd(x, w):
  return jnp.dot(x, w), (x, w)


def _matmul_bwd(residuals, g):
  x, w = residuals
  x_2d, g_2d = x.reshape(-1, x.shape[-1]), g.reshape(-1, g.shape[-1])    # [N, I], [N, O]
  x_t = jax.lax.optimization_barrier(x_2d.T)                              # [I, N], written out
  return jnp.dot(g, w.T), jnp.dot(x_t, g_2d)                              # dx [..., I], dw [I, O]


matmul.defvjp(_matmul_fwd, _matmul_bwd)


class Linear(hk.Linear):
  """``hk.Linear`` (the same parameters, names and initialisers) computed with :func:`matmul`."""

  def __call__(self, inputs, *, precision=None):
    if precision is not None:
      raise ValueError(f"Linear takes no precision (got {precision!r}); use hk.Linear for that")
    if not inputs.shape:
      raise ValueError("Linear's input must not be a scalar")
    inputs = jnp.asarray(inputs)
    self.input_size = inputs.shape[-1]
    w_init = self.w_init
    if w_init is None:
      w_init = hk.initializers.TruncatedNormal(stddev=1.0 / np.sqrt(self.input_size))
    w = hk.get_parameter("w", [self.input_size, self.output_size], inputs.dtype, init=w_init)
    out = matmul(inputs, w)
    if self.with_bias:
      out = out + hk.get_parameter("b", [self.output_size], inputs.dtype, init=self.b_init)
    return out
