"""Multi-layer perceptrons: the plain ReLU MLP of the papers and Acme's layer-normalised MLP."""
from typing import Sequence

import haiku as hk
import jax
import jax.numpy as jnp

from sdpg_control.networks.linear import Linear

NETWORK_KINDS = ("mlp", "layernorm_mlp")


class MLP(hk.Module):
  """Linear + ReLU for every size in ``hidden_sizes`` (ReLU after the last one too): [..., D] -> [..., H_last]."""

  def __init__(self, hidden_sizes: Sequence[int], name: str | None = None):
    super().__init__(name=name)
    self._sizes = tuple(hidden_sizes)

  def __call__(self, x):
    for size in self._sizes:
      x = jax.nn.relu(Linear(size)(x))
    return x


def elu(x):
  """``x`` for x > 0, ``exp(x) - 1`` otherwise: jax.nn.elu with ``exp`` in place of ``expm1``, which XLA CPU
  evaluates slower (fwd+bwd of [256, 256]: 479 against 581 us, benchmarks/results/percentile_before_after/);
  they differ by at most about 1e-7 (float32 rounding of exp near 0), gradients included (tests/test_networks.py)."""
  negative = jnp.where(x > 0, 0.0, x)  # exp of the positive side never runs, so it cannot overflow into the grad
  return jnp.where(x > 0, x, jnp.exp(negative) - 1.0)


class LayerNormMLP(hk.Module):
  """Acme's layer-normalised MLP: Linear -> LayerNorm -> tanh for the first layer, then Linear -> ELU."""

  def __init__(self, hidden_sizes: Sequence[int], name: str | None = None):
    super().__init__(name=name)
    self._sizes = tuple(hidden_sizes)

  def __call__(self, x):
    sizes = self._sizes
    x = Linear(sizes[0], w_init=hk.initializers.VarianceScaling(1.0, "fan_in", "uniform"))(x)
    x = jnp.tanh(hk.LayerNorm(axis=-1, create_scale=True, create_offset=True)(x))
    for size in sizes[1:]:
      x = elu(Linear(size, w_init=hk.initializers.VarianceScaling(1.0, "fan_in", "uniform"))(x))
    return x


def make_torso(kind: str, hidden_sizes: Sequence[int], name: str | None = None) -> hk.Module:
  """``"mlp"`` (ReLU, the papers' 400-300) or ``"layernorm_mlp"`` (Acme's)."""
  if kind == "mlp":
    return MLP(hidden_sizes, name=name)
  if kind == "layernorm_mlp":
    return LayerNormMLP(hidden_sizes, name=name)
  raise ValueError(f"unknown network kind {kind!r}; allowed: {', '.join(NETWORK_KINDS)}")
