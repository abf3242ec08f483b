"""SDPG networks: a tanh policy and the generator critic G(q | o, a). The only haiku in this agent.

The default critic is the authors' (noise at layer 2, added)::

  h1 = relu(W1 o + b1)                                   [B, 400]   once per transition
  b  = W2h h1 + W2a a + b2                               [B, 300]   once per transition
  z_j = w3 . relu(b + W2q q_j) + b3,  j = 1..n           [B, n]     the per-sample part

The per-sample part is ``generator_head``: it materialises only the [B, n, 300] pre-activations.
"""
from typing import Callable, NamedTuple

import haiku as hk
import jax
import jax.numpy as jnp
import numpy as np

from agents.sdpg.config import SDPGConfig
from sdpg_control import networks as shared
from sdpg_control.specs import EnvironmentSpec


class SDPGNetworks(NamedTuple):
  """policy_apply(params, o[..., O]) -> a[..., A];
  critic_apply(params, o[B, O], a[B, A], q[B, n, d], noise_sorted=False) -> z[B, n]. Pass ``noise_sorted=True`` only
  with noise sorted along n (as ``learning.NoiseSampler`` draws it): the default critic then takes its fast exact path."""
  policy_init: Callable
  policy_apply: Callable
  critic_init: Callable
  critic_apply: Callable
  noise_dim: int


def _head_forward(base, q, w_q, w_out, b_out):
  pre = base[:, None, :] + jnp.einsum("bnd,dh->bnh", q, w_q)          # [B, n, H]
  return jnp.einsum("bnh,h->bn", jax.nn.relu(pre), w_out) + b_out     # [B, n]


@jax.custom_vjp
def generator_head(base, q, w_q, w_out, b_out):
  """The per-sample part of the generator critic: ``z[b, j] = w_out . relu(base[b] + q[b, j] @ w_q) + b_out``.

  base [B, H] (everything that depends on (o, a) only, computed once per transition), q [B, n, d], w_q [d, H],
  w_out [H], b_out [] -> z [B, n].

  Its hand-written backward pass (6x faster than autodiff's on XLA CPU, measured in agents/sdpg/README.md) uses that
  the pre-activations are affine in (base, q): with ``m[b, j, h] = g[b, j] * 1[pre > 0]`` (g the cotangent of z),
  ``s = sum_j m`` [B, H] and ``sq = sum_j q m`` [B, d, H], the gradients are ``d_base = s * w_out``,
  ``d_w_q = w_out * sum_b sq``, ``d_w_out = sum_b (base * s) + sum_d w_q * sum_b sq`` (since relu(pre) = 1[pre > 0]
  pre), ``d_b_out = sum g``. It reduces over the sample axis first and never over the flattened B x n axis, which is
  what made autodiff's version slow. The noise gets no gradient (it is not a parameter).
  """
  return _head_forward(base, q, w_q, w_out, b_out)


def _head_fwd(base, q, w_q, w_out, b_out):
  return _head_forward(base, q, w_q, w_out, b_out), (base, q, w_q, w_out)


def _head_bwd(residuals, g):
  base, q, w_q, w_out = residuals
  pre = base[:, None, :] + jnp.einsum("bnd,dh->bnh", q, w_q)
  m = jnp.where(pre > 0, g[..., None], 0.0)                # [B, n, H]
  s = jnp.sum(m, axis=1)                                   # [B, H]
  sq = jnp.sum(jnp.einsum("bnd,bnh->bdh", q, m), axis=0)   # [d, H]
  d_base = s * w_out
  d_w_q = w_out * sq
  d_w_out = jnp.sum(base * s, axis=0) + jnp.sum(w_q * sq, axis=0)
  return d_base, jnp.zeros_like(q), d_w_q, d_w_out, jnp.sum(g)


generator_head.defvjp(_head_fwd, _head_bwd)


def _sorted_head_parts(base, q, w_q, w_out):
  """Breakpoints of each unit and the running sums that evaluate the piecewise-linear z(q) at sorted q."""
  # Unit h switches at q = c_h = -base_h / w_q_h: on above it when w_q_h > 0, below it when w_q_h < 0, and it is
  # constant (on iff base_h > 0) when w_q_h = 0. k[b, h] = #{j : q_j <= c_h}, found by binary search in sorted q.
  safe = jnp.where(w_q == 0, 1.0, w_q)
  k = jax.vmap(lambda qq, cc: jnp.searchsorted(qq, cc, side="right", method="scan_unrolled"))(q, -base / safe)
  positive, negative = w_q > 0, w_q < 0
  always = negative | ((w_q == 0) & (base > 0))   # on at j = 0 (before any switch)
  return k, positive, negative, always


def _sorted_head_forward(base, q, w_q, w_out, b_out):
  batch, n = q.shape
  k, positive, negative, always = _sorted_head_parts(base, q, w_q, w_out)
  wb = w_out * base                                    # each unit's contribution to the intercept [B, H]
  wq = jnp.broadcast_to(w_out * w_q, base.shape)       # ... and to the slope in q
  sign = jnp.where(positive, 1.0, jnp.where(negative, -1.0, 0.0))  # switches on (+) or off (-) at k
  rows = jnp.arange(batch)[:, None]
  switch_a = jnp.zeros((batch, n + 1), base.dtype).at[rows, k].add(sign * wb)
  switch_b = jnp.zeros((batch, n + 1), base.dtype).at[rows, k].add(sign * wq)
  intercept = jnp.sum(jnp.where(always, wb, 0.0), -1, keepdims=True) + jnp.cumsum(switch_a, -1)[:, :n]
  slope = jnp.sum(jnp.where(always, wq, 0.0), -1, keepdims=True) + jnp.cumsum(switch_b, -1)[:, :n]
  return intercept + slope * q + b_out, k


@jax.custom_vjp
def generator_head_sorted(base, q, w_q, w_out, b_out):
  """:func:`generator_head` for scalar noise sorted ascending along n, in O(B (H log n + n)) instead of O(B n H).

  base [B, H], q [B, n] (sorted ascending in each row), w_q [H], w_out [H], b_out [] -> z [B, n].

  For each transition ``z(q) = sum_h w_out_h relu(base_h + w_q_h q)`` is piecewise linear in the scalar q, with unit
  h switching at ``c_h = -base_h / w_q_h``. A binary search places every switch among the sorted q_j; a scatter of
  each unit's intercept and slope at its switch and a cumulative sum over j give ``z_j = A_j + B_j q_j`` exactly,
  without the [B, n, H] pre-activations. The backward pass uses prefix sums of the cotangent (and of cotangent * q)
  gathered at the switches. Equal to :func:`generator_head` up to float rounding (tested). Unsorted q gives wrong
  values: use it only with sorted noise (``learning.NoiseSampler`` draws it sorted).
  """
  return _sorted_head_forward(base, q, w_q, w_out, b_out)[0]


def _sorted_head_fwd(base, q, w_q, w_out, b_out):
  z, k = _sorted_head_forward(base, q, w_q, w_out, b_out)
  return z, (base, q, w_q, w_out, k)


def _sorted_head_bwd(residuals, g):
  base, q, w_q, w_out, k = residuals
  zero = jnp.zeros_like(g[:, :1])
  positive, negative = w_q > 0, w_q < 0
  constant_on = (w_q == 0) & (base > 0)

  def active_sum(values):
    """sum_j values[b, j] over the samples where unit h is on: [B, n] -> [B, H]."""
    prefix = jnp.concatenate([zero, jnp.cumsum(values, -1)], -1)     # exclusive prefix sums [B, n + 1]
    total = prefix[:, -1:]
    before = jnp.take_along_axis(prefix, k, axis=1)                  # sum over j < k
    return jnp.where(positive, total - before, jnp.where(negative, before, jnp.where(constant_on, total, 0.0)))

  s, sq = active_sum(g), active_sum(g * q)
  d_base = w_out * s
  d_w_q = w_out * jnp.sum(sq, axis=0)
  d_w_out = jnp.sum(base * s + w_q * sq, axis=0)
  return d_base, jnp.zeros_like(q), d_w_q, d_w_out, jnp.sum(g)


generator_head_sorted.defvjp(_sorted_head_fwd, _sorted_head_bwd)


def generator_head_reference(base, q, w_q, w_out, b_out):
  """The same function as :func:`generator_head` with autodiff's backward pass (for tests and benchmarks)."""
  return _head_forward(base, q, w_q, w_out, b_out)


def _linear_params(in_dim, out_dim, name, fan_in=None, bias=True):
  """Haiku-Linear-style parameters (truncated normal, std 1/sqrt(fan_in)) without the layer's call."""
  fan_in = in_dim if fan_in is None else fan_in
  w = hk.get_parameter(f"{name}_w", (in_dim, out_dim),
                       init=hk.initializers.TruncatedNormal(1.0 / np.sqrt(fan_in)))
  b = hk.get_parameter(f"{name}_b", (out_dim,), init=jnp.zeros) if bias else None
  return w, b


def make_networks(spec: EnvironmentSpec, config: SDPGConfig) -> SDPGNetworks:
  act_dim, d = spec.act_dim, config.noise_dim
  h1_size, h2_size = config.critic_hidden_sizes
  layernorm = config.normalization == "layernorm"

  def norm(x, name):
    return hk.LayerNorm(-1, True, True, name=name)(x) if layernorm else x

  def policy_fn(o):
    if layernorm and config.network == "mlp":
      h = o
      for i, size in enumerate(config.policy_hidden_sizes):
        h = jax.nn.relu(norm(hk.Linear(size, name=f"policy_{i}")(h), f"policy_ln_{i}"))
    else:
      h = shared.make_torso(config.network, config.policy_hidden_sizes, name="policy_torso")(o)
    return jnp.tanh(hk.Linear(act_dim, w_init=hk.initializers.VarianceScaling(1e-4), name="policy_head")(h))

  def critic_fn(o, a, q, noise_sorted: bool = False):
    """o [B, O], a [B, A], q [B, n, d] -> z [B, n]; ``noise_sorted`` promises q sorted ascending along n."""
    concat = config.noise_mode == "concat"
    if config.noise_layer == 2:
      h1 = jax.nn.relu(norm(hk.Linear(h1_size, name="critic_1")(o), "critic_ln_1"))
      fan_in = (h1_size + act_dim + d) if concat else None
      # Three linear maps (of h1, a and q) and one bias: the authors' separate layers' biases sum to one.
      w_h, b2 = _linear_params(h1_size, h2_size, "critic_2h", fan_in)
      w_a, _ = _linear_params(act_dim, h2_size, "critic_2a", fan_in, bias=False)
      w_q, _ = _linear_params(d, h2_size, "critic_2q", fan_in, bias=False)
      base = h1 @ w_h + a @ w_a + b2                                 # [B, H2], once per transition
      if not layernorm:
        w3, b3 = _linear_params(h2_size, 1, "critic_3")
        if noise_sorted and d == 1:
          return generator_head_sorted(base, q[..., 0], w_q[0], w3[:, 0], b3[0])
        return generator_head(base, q, w_q, w3[:, 0], b3[0])
      h2 = jax.nn.relu(norm(base[:, None, :] + jnp.einsum("bnd,dh->bnh", q, w_q), "critic_ln_2"))
    else:
      n = q.shape[1]
      fan_in = (spec.obs_dim + d) if concat else None
      w_o, b1 = _linear_params(spec.obs_dim, h1_size, "critic_1o", fan_in)
      w_q, _ = _linear_params(d, h1_size, "critic_1q", fan_in, bias=False)
      pre1 = (o @ w_o + b1)[:, None, :] + jnp.einsum("bnd,dh->bnh", q, w_q)
      h1 = jax.nn.relu(norm(pre1, "critic_ln_1"))                    # [B, n, H1]
      a_n = jnp.broadcast_to(a[:, None, :], (a.shape[0], n, act_dim))
      h2 = jax.nn.relu(norm(hk.Linear(h2_size, name="critic_2")(jnp.concatenate([h1, a_n], -1)), "critic_ln_2"))
    return hk.Linear(1, name="critic_3")(h2)[..., 0]

  policy = hk.without_apply_rng(hk.transform(policy_fn))
  critic = hk.without_apply_rng(hk.transform(critic_fn))
  dummy_o = np.zeros((1, spec.obs_dim), np.float32)
  dummy_a = np.zeros((1, act_dim), np.float32)
  dummy_q = np.zeros((1, 2, d), np.float32)
  return SDPGNetworks(
      policy_init=lambda key: policy.init(key, dummy_o),
      policy_apply=policy.apply,
      critic_init=lambda key: critic.init(key, dummy_o, dummy_a, dummy_q),
      critic_apply=critic.apply,
      noise_dim=d,
  )


def sample_noise(key, shape):
  """Standard-normal generator noise q ~ N(0, I) of ``shape`` [B, n, d] from a jax PRNG key (unsorted).

  The learner draws its noise on the host instead (``learning.NoiseSampler``, sorted for the fast critic path); this
  one serves evaluation and users' own code.
  """
  return jax.random.normal(key, shape)
