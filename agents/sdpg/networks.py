"""SDPG networks: a tanh policy and the generator critic G(q | o, a). The only haiku in this agent.

The authors' critic (noise and action at layer 2; ``action_layer=1`` moves the action to layer 1, with the
observation, as D4PG's and TD3's critics take it)::

  h1 = relu(W1 o + b1)                                   [B, 400]   once per transition
  b  = W2h h1 + W2a a + b2                               [B, 300]   once per transition
  z_j = w3 . relu(b + W2q q_j) + b3,  j = 1..n           [B, n]     the per-sample part

The per-sample part is ``generator_head``: it runs in chunks of transitions whose [chunk, n, 300] pre-activations
stay in cache.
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
  """policy_pre_tanh(params, o[..., O]) -> u[..., A]; policy_apply = tanh(policy_pre_tanh) -> a[..., A];
  critic_apply(params, o[B, O], a[B, A], q[B, n, d]) -> z[B, K n]: the K = ``num_critics`` generators' samples side by
  side (columns k n .. (k + 1) n - 1 are generator k's), all driven by the same noise; critic_first_apply(params, o,
  a, q) -> z[B, n]: generator 0's samples alone, from the same parameters (the others are not evaluated), equal to
  critic_apply's first n columns."""
  policy_init: Callable
  policy_pre_tanh: Callable
  policy_apply: Callable
  critic_init: Callable
  critic_apply: Callable
  critic_first_apply: Callable
  noise_dim: int
  act_dim: int


# Transitions per chunk of the per-sample head. The head's [B, n, H] tensors (15.6 MB at B = 256, n = 51, H = 300)
# do not fit in cache; in chunks of 8 transitions (0.5 MB) they stay there. Measured on the default update
# (benchmarks/sdpg_head_chunk.py, 2-core CPU, D4PG 13.6 ms alongside): chunks of 2 / 4 / 8 / 16 / 32 / 256 took
# 17.0 / 16.8 / 15.9 / 18.3 / 20.4 / 43.9 ms per update.
HEAD_CHUNK = 8
# Chunks per iteration of the loop over them (``jax.lax.scan``'s ``unroll``; 1 is ``jax.lax.map``, True the whole
# loop written out). Fewer iterations gained nothing measurable on the recipe's twin update (AVX-512 host, one pinned
# process, runs paused; benchmarks/results/sdpg_head_unroll.json): medians of 3 repeats, chunk 8 at unroll 1 / 2 / 4
# 17.91 / 15.46 / 16.70 ms, chunk 16 15.38 / 15.95 / 17.20 ms, each setting's three repeats 1.5-3.0 ms apart (D4PG's
# 1.7); the whole loop written out (True) was not timed. So the default stays one chunk per iteration.
HEAD_UNROLL = 1


def _pre_activations(base, q, w_q):
  """base [C, H], q [C, n, d], w_q [d, H] -> base + q @ w_q [C, n, H] (a broadcast product for scalar noise)."""
  if q.shape[-1] == 1:
    return base[:, None, :] + q[..., 0][:, :, None] * w_q[0]
  return base[:, None, :] + jnp.einsum("cnd,dh->cnh", q, w_q)


def _chunked(fn, *arrays):
  """``fn`` over chunks of HEAD_CHUNK transitions (a ``jax.lax.scan``): arrays [B, ...] -> fn's outputs [B / C, C, ...].

  A batch that is not a multiple of the chunk is padded with zeros; callers drop the padded rows."""
  batch = arrays[0].shape[0]
  pad = -batch % HEAD_CHUNK
  chunks = [jnp.pad(x, ((0, pad),) + ((0, 0),) * (x.ndim - 1)).reshape((-1, HEAD_CHUNK) + x.shape[1:])
            for x in arrays]
  _, out = jax.lax.scan(lambda carry, xs: (carry, fn(*xs)), None, chunks, unroll=HEAD_UNROLL)
  return out


def _unchunk(x, batch):
  return x.reshape((-1,) + x.shape[2:])[:batch]


@jax.custom_vjp
def generator_head(base, q, w_q, w_out, b_out):
  """The per-sample part of the generator critic: ``z[b, j] = w_out . relu(base[b] + q[b, j] @ w_q) + b_out``.

  base [B, H] (everything that depends on (o, a) only, computed once per transition), q [B, n, d], w_q [d, H],
  w_out [H], b_out [] -> z [B, n].

  Forward and backward run over chunks of HEAD_CHUNK transitions, so the [chunk, n, H] pre-activations stay in cache
  (see HEAD_CHUNK for the measured update times). The hand-written backward pass uses that the
  pre-activations are affine in (base, q): with the mask ``M[b, j, h] = 1[pre > 0]``, g the cotangent of z,
  ``s[b, h] = sum_j g[b, j] M[b, j, h]`` and ``sq[d, h] = sum_b sum_j g[b, j] q[b, j, d] M[b, j, h]`` (one batched
  matrix product per chunk), the gradients are ``d_base = s * w_out``, ``d_w_q = w_out * sq``,
  ``d_w_out = sum_b (base * s) + sum_d w_q * sq`` (since relu(pre) = M pre), ``d_b_out = sum g``. It reduces over the
  sample axis first and never over the flattened B x n axis, which is what made autodiff's version slow. The noise
  gets no gradient (it is not a parameter).
  """
  z = _chunked(lambda base, q: jax.nn.relu(_pre_activations(base, q, w_q)) @ w_out, base, q)
  return _unchunk(z, base.shape[0]) + b_out


def _head_fwd(base, q, w_q, w_out, b_out):
  return generator_head(base, q, w_q, w_out, b_out), (base, q, w_q, w_out)


def _head_bwd(residuals, g):
  base, q, w_q, w_out = residuals

  def chunk(base, q, g):
    mask = (_pre_activations(base, q, w_q) > 0).astype(base.dtype)                  # [C, n, H]
    g_q = jnp.concatenate([g[:, None, :], g[:, None, :] * jnp.swapaxes(q, 1, 2)], 1)  # [C, 1 + d, n]: g, g q
    r = jnp.einsum("ckn,cnh->ckh", g_q, mask)                                          # [C, 1 + d, H]
    return r[:, 0], jnp.sum(base * r[:, 0], 0), jnp.sum(r[:, 1:], 0)

  s, base_s, sq = _chunked(chunk, base, q, g)
  s, sq = _unchunk(s, base.shape[0]), jnp.sum(sq, 0)                                   # [B, H], [d, H]
  d_w_out = jnp.sum(base_s, 0) + jnp.sum(w_q * sq, 0)
  return s * w_out, jnp.zeros_like(q), w_out * sq, d_w_out, jnp.sum(g)


generator_head.defvjp(_head_fwd, _head_bwd)


def generator_head_reference(base, q, w_q, w_out, b_out):
  """The same function as :func:`generator_head`, unchunked, with autodiff's backward pass (for tests)."""
  pre = base[:, None, :] + jnp.einsum("bnd,dh->bnh", q, w_q)          # [B, n, H]
  return jnp.einsum("bnh,h->bn", jax.nn.relu(pre), w_out) + b_out     # [B, n]


def _linear_params(in_dim, out_dim, name, fan_in=None, bias=True):
  """Haiku-Linear-style parameters (truncated normal, std 1/sqrt(fan_in)) without the layer's call."""
  fan_in = in_dim if fan_in is None else fan_in
  w = hk.get_parameter(f"{name}_w", (in_dim, out_dim),
                       init=hk.initializers.TruncatedNormal(1.0 / np.sqrt(fan_in)))
  b = hk.get_parameter(f"{name}_b", (out_dim,), init=jnp.zeros) if bias else None
  return w, b


def cosine_noise_features(q, num_features: int):
  """q [..., 1] standard-normal noise -> [..., K] features ``cos(pi k Phi(q))``, k = 1..K (IQN's quantile embedding
  of the level ``Phi(q)`` in (0, 1))."""
  level = jax.scipy.special.ndtr(q)                                        # [..., 1]
  return jnp.cos(jnp.pi * jnp.arange(1, num_features + 1, dtype=q.dtype) * level)


def make_networks(spec: EnvironmentSpec, config: SDPGConfig) -> SDPGNetworks:
  act_dim = spec.act_dim
  d = config.noise_features or config.noise_dim   # the width of what enters the critic per sample
  h1_size, h2_size = config.critic_hidden_sizes
  layernorm = config.normalization == "layernorm"

  def norm(x, name):
    return hk.LayerNorm(-1, True, True, name=name)(x) if layernorm else x

  def policy_fn(o):
    """o [..., O] -> the pre-tanh output u [..., A]."""
    if layernorm and config.network == "mlp":
      h = o
      for i, size in enumerate(config.policy_hidden_sizes):
        h = jax.nn.relu(norm(shared.Linear(size, name=f"policy_{i}")(h), f"policy_ln_{i}"))
    else:
      h = shared.make_torso(config.network, config.policy_hidden_sizes, name="policy_torso")(o)
    return shared.Linear(act_dim, w_init=hk.initializers.VarianceScaling(1e-4), name="policy_head")(h)

  def generator_fn(o, a, q):
    """One generator: o [B, O], a [B, A], q [B, n, d] (the noise as it enters: :func:`embedded`) -> z [B, n]."""
    concat = config.noise_mode == "concat"
    action_first = config.action_layer == 1
    if config.noise_layer == 2:
      x1 = jnp.concatenate([o, a], -1) if action_first else o
      h1 = jax.nn.relu(norm(shared.Linear(h1_size, name="critic_1")(x1), "critic_ln_1"))
      fan_in = (h1_size + (0 if action_first else act_dim) + d) if concat else None
      # Linear maps of h1, (a) and q and one bias: the authors' separate layers' biases sum to one.
      w_h, b2 = _linear_params(h1_size, h2_size, "critic_2h", fan_in)
      w_q, _ = _linear_params(d, h2_size, "critic_2q", fan_in, bias=False)
      base = shared.matmul(h1, w_h) + b2                             # [B, H2], once per transition
      if not action_first:
        w_a, _ = _linear_params(act_dim, h2_size, "critic_2a", fan_in, bias=False)
        base = base + shared.matmul(a, w_a)
      w3, b3 = _linear_params(h2_size, 1, "critic_3")
      return generator_head(base, q, w_q, w3[:, 0], b3[0])
    else:
      n = q.shape[1]
      x1 = jnp.concatenate([o, a], -1) if action_first else o
      fan_in = (x1.shape[-1] + d) if concat else None
      w_o, b1 = _linear_params(x1.shape[-1], h1_size, "critic_1o", fan_in)
      w_q, _ = _linear_params(d, h1_size, "critic_1q", fan_in, bias=False)
      pre1 = (shared.matmul(x1, w_o) + b1)[:, None, :] + jnp.einsum("bnd,dh->bnh", q, w_q)
      h1 = jax.nn.relu(norm(pre1, "critic_ln_1"))                    # [B, n, H1]
      if not action_first:
        a_n = jnp.broadcast_to(a[:, None, :], (a.shape[0], n, act_dim))
        h1 = jnp.concatenate([h1, a_n], -1)
      h2 = jax.nn.relu(shared.Linear(h2_size, name="critic_2")(h1))
      return shared.Linear(1, name="critic_3")(h2)[..., 0]

  def embedded(q):
    """q [B, n, noise_dim] -> what enters every generator, [B, n, d]: q itself, or its cosine features (computed once
    for all K generators)."""
    return cosine_noise_features(q, config.noise_features) if config.noise_features else q

  def scaled_generator(o, a, q):
    """generator_fn's samples in return units: z = value_scale * the network's output."""
    z = generator_fn(o, a, q)
    return z if config.value_scale == 1.0 else config.value_scale * z

  def critic_fn(o, a, q):
    """o [B, O], a [B, A], q [B, n, d] -> z [B, K n]. One generator keeps its parameter names unscoped (run folders
    from before the option load); K > 1 scope theirs ``generator_k/``."""
    q = embedded(q)
    if config.num_critics == 1:
      return scaled_generator(o, a, q)
    zs = []
    for k in range(config.num_critics):
      with hk.name_scope(f"generator_{k}"):
        zs.append(scaled_generator(o, a, q))
    return jnp.concatenate(zs, -1)

  def critic_first_fn(o, a, q):
    """o [B, O], a [B, A], q [B, n, d] -> generator 0's z [B, n], under critic_fn's parameter names."""
    q = embedded(q)
    if config.num_critics == 1:
      return scaled_generator(o, a, q)
    with hk.name_scope("generator_0"):
      return scaled_generator(o, a, q)

  policy = hk.without_apply_rng(hk.transform(policy_fn))
  critic = hk.without_apply_rng(hk.transform(critic_fn))
  critic_first = hk.without_apply_rng(hk.transform(critic_first_fn))
  dummy_o = np.zeros((1, spec.obs_dim), np.float32)
  dummy_a = np.zeros((1, act_dim), np.float32)
  dummy_q = np.zeros((1, 2, config.noise_dim), np.float32)
  return SDPGNetworks(
      policy_init=jax.jit(lambda key: policy.init(key, dummy_o)),
      policy_pre_tanh=policy.apply,
      policy_apply=lambda params, o: jnp.tanh(policy.apply(params, o)),
      critic_init=jax.jit(lambda key: critic.init(key, dummy_o, dummy_a, dummy_q)),
      critic_apply=critic.apply,
      critic_first_apply=critic_first.apply,
      noise_dim=config.noise_dim,
      act_dim=act_dim,
  )


def sample_noise(key, shape):
  """Standard-normal generator noise q ~ N(0, I) of ``shape`` [B, n, d] from a jax PRNG key.

  The learner draws its noise on the host instead (``learning.NoiseSampler``); this one serves evaluation and users'
  own code.
  """
  return jax.random.normal(key, shape)
