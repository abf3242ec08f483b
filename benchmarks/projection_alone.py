"""The D4PG critic loss with its gradient, alone: rlax's categorical projection against two uniform-support variants.

  taskset -c 0 python benchmarks/projection_alone.py

Batch 256, 51 atoms on [-150, 250]; prints each variant's loss and its largest gradient difference from rlax, then
3 rounds of 200 jitted calls each (us per call). ``scatter`` is the variant tried in the whole update
(``benchmarks/results/projection_ab.json``); its output of 2026-12-17 is ``benchmarks/results/projection_alone.log``.
"""
import time, jax, jax.numpy as jnp, numpy as np, rlax
K, B = 51, 256
atoms = jnp.linspace(-150., 250., K)
def ref(logits_tm1, r, d, logits_t):
  return jnp.mean(jax.vmap(rlax.categorical_td_learning, in_axes=(None,0,0,0,None,0))(atoms, logits_tm1, r, d, atoms, logits_t))
def hat(logits_tm1, r, d, logits_t):
  delta = (atoms[-1]-atoms[0])/(K-1)
  z = jnp.clip(r[:,None] + d[:,None]*atoms[None], atoms[0], atoms[-1])
  b = (z - atoms[0]) / delta                      # [B, K] fractional index
  w = jnp.maximum(0., 1. - jnp.abs(b[:, None, :] - jnp.arange(K, dtype=b.dtype)[None, :, None]))  # [B, Kq, Kp]
  m = jnp.einsum('bqp,bp->bq', w, jax.nn.softmax(logits_t))
  m = jax.lax.stop_gradient(m)
  return jnp.mean(-jnp.sum(m * jax.nn.log_softmax(logits_tm1), -1))
def scatter(logits_tm1, r, d, logits_t):
  delta = (atoms[-1]-atoms[0])/(K-1)
  z = jnp.clip(r[:,None] + d[:,None]*atoms[None], atoms[0], atoms[-1])
  b = (z - atoms[0]) / delta
  l = jnp.clip(jnp.floor(b), 0, K-2); frac = b - l; li = l.astype(jnp.int32)
  p = jax.nn.softmax(logits_t)
  rows = jnp.arange(B)[:, None]
  m = jnp.zeros((B, K)).at[rows, li].add(p*(1-frac)).at[rows, li+1].add(p*frac)
  m = jax.lax.stop_gradient(m)
  return jnp.mean(-jnp.sum(m * jax.nn.log_softmax(logits_tm1), -1))
key = jax.random.PRNGKey(0); k1,k2,k3 = jax.random.split(key,3)
lt = jax.random.normal(k1,(B,K)); lq = jax.random.normal(k2,(B,K)); r = jax.random.uniform(k3,(B,), minval=-20, maxval=3); d = jnp.full((B,), 0.99**3)
fs = {n: jax.jit(jax.value_and_grad(f)) for n,f in [("rlax",ref),("hat",hat),("scatter",scatter)]}
vals = {n: f(lq, r, d, lt) for n,f in fs.items()}
for n,(v,g) in vals.items(): print(n, float(v), float(jnp.max(jnp.abs(g-vals['rlax'][1]))))
for rep in range(3):
  for n,f in fs.items():
    jax.block_until_ready(f(lq,r,d,lt)); t=time.perf_counter()
    for _ in range(200): out=f(lq,r,d,lt)
    jax.block_until_ready(out); print(rep, n, f"{(time.perf_counter()-t)/200*1e6:.0f} us")
