"""The sorted-noise formulations of SDPG's per-sample head (benchmarks/sdpg_head_sorted.py) compute the head.

They are a measured alternative, not the agent's head; this keeps the benchmark's record reproducible."""
import jax.numpy as jnp
import numpy as np
import pytest

import benchmark_modules


def sorted_heads():
  return benchmark_modules.load("sdpg_head_sorted.py", "sdpg_head_sorted")


@pytest.mark.parametrize("name", ["breakpoints", "counted"])
def test_sorted_noise_heads_match_the_reference(name):
  module = sorted_heads()
  args, g = module.inputs(batch=11, n=7, width=13, seed=3)   # 11 is not a multiple of the chunk (8)
  errors = module.max_errors(module.HEADS[name], args, g)
  assert max(errors) < 1e-4, errors


def test_a_unit_active_on_a_run_of_sorted_samples():
  # One unit, w_q = -2, base = 1: active where 1 - 2 q > 0, i.e. q < 0.5: of q = (-1, 0, 0.4, 0.6, 2) the first three.
  # z_j = w_out (1 - 2 q_j) there and 0 after: with w_out = 3, b_out = 0: 9, 3, 0.6, 0, 0.
  module = sorted_heads()
  base, q = jnp.array([[1.0]]), jnp.array([[-1.0, 0.0, 0.4, 0.6, 2.0]])
  for name in ("breakpoints", "counted"):
    z = module.HEADS[name](base, q, jnp.array([-2.0]), jnp.array([3.0]), jnp.float32(0.0))
    np.testing.assert_allclose(z, [[9.0, 3.0, 0.6, 0.0, 0.0]], atol=1e-6)
