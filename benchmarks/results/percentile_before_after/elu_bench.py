import time, jax, jax.numpy as jnp, numpy as np
from sdpg_control.networks.mlp import elu as elu_exp  # the exp(x) - 1 ELU the torsos now use (same function)
x = jnp.asarray(np.random.default_rng(0).standard_normal((256, 256), dtype=np.float32))
for name, f in (("jax.nn.elu", jax.nn.elu), ("exp-1", elu_exp), ("relu", jax.nn.relu), ("tanh", jnp.tanh)):
  g = jax.jit(jax.value_and_grad(lambda x: jnp.sum(f(x) * x)))
  jax.block_until_ready(g(x))
  ts = []
  for _ in range(5):
    t = time.perf_counter()
    for _ in range(200):
      out = g(x)
    jax.block_until_ready(out); ts.append((time.perf_counter() - t) / 200 * 1e6)
  print(f"{name}: {np.median(ts):.1f} us per fwd+bwd of [256,256]")
print("max diff", float(jnp.max(jnp.abs(jax.nn.elu(x) - elu_exp(x)))))
