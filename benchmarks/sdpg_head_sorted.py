"""SDPG's per-sample head against two formulations that use sorted noise, each timed alone, alternating, in one process.

  python benchmarks/sdpg_head_sorted.py --head_repeats=5 --head_out=benchmarks/results/sdpg_head_sorted.json

With scalar noise (the recipe's ``noise_dim=1``) and ReLU, one generator's samples
``z[b, j] = sum_h w_out[h] relu(base[b, h] + q[b, j] w_q[h]) + b_out`` are piecewise linear in ``q[b, j]``: unit h is
active on one side of its breakpoint ``t[b, h] = -base[b, h] / w_q[h]``. With each transition's noise sorted
(ascending in j; the loss and every risk measure are invariant to the order of the samples), a unit's active samples
are a run of consecutive j, so the head can avoid its [B, n, H] tensors:

- ``chunked``: today's ``agents.sdpg.networks.generator_head`` (dense, [8, n, H] chunks, hand-written backward).
- ``breakpoints``: the forward counts the samples below each breakpoint (``jnp.searchsorted``, [B, H]), scatter-adds
  each unit's two coefficients (w_out base, w_out w_q) at its run's start into [B, n + 1, 2] and takes a cumsum over j:
  O(B H log n) instead of O(B n H). The backward reads each unit's run sums of g and g q from suffix sums (a gather).
- ``counted``: today's dense forward that also counts each unit's active samples ([B, H]); the backward is the gather
  of ``breakpoints`` (no [B, n, H] recompute).

Each is checked against ``generator_head_reference`` (forward and gradients) before timing. Forward alone and forward
with backward (``jax.value_and_grad`` of ``sum(z * g)``) are timed, medians over ``--head_repeats`` alternating rounds.
Measured 2026-12-22 (walker widths: B = 256, n = 51, H = 256): see ``benchmarks/results/sdpg_head_sorted.md``.
"""
import os
import platform
import time

from absl import app, flags

import jax
import jax.numpy as jnp
import numpy as np

from agents.sdpg import networks as sdpg_networks

FLAGS = flags.FLAGS
flags.DEFINE_integer("head_batch", 256, "Transitions B.")
flags.DEFINE_integer("head_samples", 51, "Samples n per transition.")
flags.DEFINE_integer("head_width", 256, "Hidden units H of the generator's second layer.")
flags.DEFINE_integer("head_calls", 200, "Timed calls per measurement.")
flags.DEFINE_integer("head_repeats", 5, "Alternating rounds (medians reported).")
flags.DEFINE_string("head_out", "", "Write the results as JSON here (and a table beside it, .md).")


def _runs(base, q, w_q):
  """base [B, H], q [B, n] ascending, w_q [H] -> (k [B, H], up [H]): unit h of transition b is active
  (base + q w_q > 0) for j >= k if up[h] else for j < k (w_q[h] = 0 counts as up: k = 0 or n)."""
  up = w_q >= 0
  safe = jnp.where(w_q == 0, 1.0, w_q)
  t = jnp.where(w_q == 0, jnp.where(base > 0, -jnp.inf, jnp.inf), -base / safe)     # [B, H] breakpoints
  below = jax.vmap(lambda row, ts: jnp.searchsorted(row, ts, side="right"))(q, t)     # #{j: q_j <= t}
  above = jax.vmap(lambda row, ts: jnp.searchsorted(row, ts, side="left"))(q, t)      # #{j: q_j < t}
  return jnp.where(up, below, above), up


def _run_sums(k, up, g, q):
  """Each unit's sums over its active run: k [B, H], up [H], g [B, n], q [B, n] -> S [B, H, 2] (sum g, sum g q)."""
  batch, n = g.shape
  gq = jnp.stack([g, g * q], -1)                                                      # [B, n, 2]
  suffix = jnp.cumsum(gq[:, ::-1], 1)[:, ::-1]                                        # sum over j' >= j
  suffix = jnp.concatenate([suffix, jnp.zeros((batch, 1, 2), g.dtype)], 1)            # [B, n + 1, 2]
  at_k = jnp.take_along_axis(suffix, k[..., None], 1)                                 # [B, H, 2]
  return jnp.where(up[None, :, None], at_k, suffix[:, :1] - at_k)


def _grads(base, w_q, w_out, g, S):
  s, sq = S[..., 0], jnp.sum(S[..., 1], 0)                                            # [B, H], [H]
  return s * w_out, w_out * sq, jnp.sum(base * s, 0) + w_q * sq, jnp.sum(g)


@jax.custom_vjp
def breakpoints_head(base, q, w_q, w_out, b_out):
  """base [B, H], q [B, n] ascending per row, w_q [H], w_out [H], b_out [] -> z [B, n]."""
  batch, n = q.shape
  k, up = _runs(base, q, w_q)
  c = jnp.stack([w_out * base, jnp.broadcast_to(w_out * w_q, base.shape)], -1)        # [B, H, 2]
  rows = jnp.broadcast_to(jnp.arange(batch)[:, None], k.shape)
  sign = jnp.where(up, 1.0, -1.0)[None, :, None]
  diff = jnp.zeros((batch, n + 1, 2), base.dtype).at[rows, k].add(sign * c)          # a run starts (+) or ends (-)
  diff = diff.at[:, 0].add(jnp.sum(jnp.where(up, 0.0, 1.0)[None, :, None] * c, 1))   # down units start at j = 0
  coef = jnp.cumsum(diff, 1)[:, :n]                                                   # [B, n, 2]
  return coef[..., 0] + coef[..., 1] * q + b_out


def _breakpoints_fwd(base, q, w_q, w_out, b_out):
  return breakpoints_head(base, q, w_q, w_out, b_out), (base, q, w_q, w_out)


def _breakpoints_bwd(residuals, g):
  base, q, w_q, w_out = residuals
  k, up = _runs(base, q, w_q)
  d_base, d_w_q, d_w_out, d_b_out = _grads(base, w_q, w_out, g, _run_sums(k, up, g, q))
  return d_base, jnp.zeros_like(q), d_w_q, d_w_out, d_b_out


breakpoints_head.defvjp(_breakpoints_fwd, _breakpoints_bwd)


@jax.custom_vjp
def counted_head(base, q, w_q, w_out, b_out):
  """The dense chunked forward (q [B, n] ascending per row), as ``generator_head``."""
  return sdpg_networks.generator_head(base, q[..., None], w_q[None], w_out, b_out)


def _counted_fwd(base, q, w_q, w_out, b_out):
  def chunk(base, q):
    pre = sdpg_networks._pre_activations(base, q[..., None], w_q[None])                # [C, n, H]
    return jax.nn.relu(pre) @ w_out, jnp.sum(pre > 0, 1, dtype=jnp.int32)
  z, active = sdpg_networks._chunked(chunk, base, q)
  batch = base.shape[0]
  return sdpg_networks._unchunk(z, batch) + b_out, (base, q, w_q, w_out, sdpg_networks._unchunk(active, batch))


def _counted_bwd(residuals, g):
  base, q, w_q, w_out, active = residuals
  up = w_q >= 0
  k = jnp.where(up, q.shape[1] - active, active)
  d_base, d_w_q, d_w_out, d_b_out = _grads(base, w_q, w_out, g, _run_sums(k, up, g, q))
  return d_base, jnp.zeros_like(q), d_w_q, d_w_out, d_b_out


counted_head.defvjp(_counted_fwd, _counted_bwd)


def chunked_head(base, q, w_q, w_out, b_out):
  return sdpg_networks.generator_head(base, q[..., None], w_q[None], w_out, b_out)


HEADS = {"chunked": chunked_head, "breakpoints": breakpoints_head, "counted": counted_head}


def inputs(batch, n, width, seed=0):
  """Random head inputs (q sorted per row; w_q with one zero entry) and a cotangent g [B, n]."""
  rng = np.random.default_rng(seed)
  w_q = rng.normal(size=(width,)).astype(np.float32)
  w_q[0] = 0.0
  args = (rng.normal(size=(batch, width)).astype(np.float32), np.sort(rng.normal(size=(batch, n)), 1).astype(np.float32),
          w_q, (rng.normal(size=(width,)) / np.sqrt(width)).astype(np.float32), np.float32(0.1))
  return tuple(jnp.asarray(a) for a in args), jnp.asarray(rng.normal(size=(batch, n)).astype(np.float32))


def max_errors(head, args, g):
  """Largest |difference| from generator_head_reference: forward, then d base, d w_q, d w_out, d b_out."""
  def ref(base, q, w_q, w_out, b_out):
    return sdpg_networks.generator_head_reference(base, q[..., None], w_q[None], w_out, b_out)
  errors = [float(jnp.max(jnp.abs(head(*args) - ref(*args))))]
  grad = lambda f: jax.grad(lambda *a: jnp.sum(f(*a) * g), argnums=(0, 2, 3, 4))(*args)
  errors += [float(jnp.max(jnp.abs(a - b))) for a, b in zip(grad(head), grad(ref))]
  return errors


def main(argv):
  del argv
  args, g = inputs(FLAGS.head_batch, FLAGS.head_samples, FLAGS.head_width)
  calls = {}
  for name, head in HEADS.items():
    errors = max_errors(head, args, g)
    assert max(errors) < 1e-3 * (1 + float(jnp.max(jnp.abs(args[0])))), (name, errors)
    print(f"{name}: max errors against the reference {['%.1e' % e for e in errors]}", flush=True)
    calls[f"{name}_forward"] = jax.jit(head)
    calls[f"{name}_forward_backward"] = jax.jit(jax.value_and_grad(lambda *a, h=head: jnp.sum(h(*a) * g),
                                                                   argnums=(0, 2, 3, 4)))
  for f in calls.values():
    jax.block_until_ready(f(*args))
  ms = {name: [] for name in calls}
  for r in range(FLAGS.head_repeats):
    for name, f in calls.items():
      start = time.perf_counter()
      for _ in range(FLAGS.head_calls):
        out = f(*args)
      jax.block_until_ready(out)
      ms[name].append(1e3 * (time.perf_counter() - start) / FLAGS.head_calls)
    print(f"round {r}: " + "  ".join(f"{k} {v[-1]:.3f}" for k, v in ms.items()), flush=True)
  median = {k: float(np.median(v)) for k, v in ms.items()}
  results = {"jax": jax.__version__, "platform": platform.platform(), "cpu_affinity": sorted(os.sched_getaffinity(0)),
             "batch": FLAGS.head_batch, "samples": FLAGS.head_samples, "width": FLAGS.head_width,
             "calls": FLAGS.head_calls, "ms_per_call": ms, "median_ms": median,
             "ratio_to_chunked": {k: median[k] / median["chunked_" + k.split("_", 1)[1]] for k in median}}
  lines = ["| head | forward (ms) | x chunked | forward + backward (ms) | x chunked |", "|---|---|---|---|---|"]
  for name in HEADS:
    f, fb = f"{name}_forward", f"{name}_forward_backward"
    lines.append(f"| {name} | {median[f]:.3f} | {results['ratio_to_chunked'][f]:.2f} | {median[fb]:.3f} | "
                 f"{results['ratio_to_chunked'][fb]:.2f} |")
  print("\n".join(lines))
  if FLAGS.head_out:
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.head_out, results,
                       f"B = {FLAGS.head_batch}, n = {FLAGS.head_samples}, H = {FLAGS.head_width}, medians of "
                       f"{FLAGS.head_repeats} alternating rounds of {FLAGS.head_calls} calls "
                       "(`benchmarks/sdpg_head_sorted.py`)\n\n" + "\n".join(lines) + "\n", indent=1)


if __name__ == "__main__":
  app.run(main)
