"""D4PG networks: a tanh policy and a categorical critic on (o, a). The only haiku in this agent."""
from typing import Callable, NamedTuple

import haiku as hk
import jax
import jax.numpy as jnp
import numpy as np

from agents.d4pg.config import D4PGConfig
from sdpg_control import networks as shared
from sdpg_control.specs import EnvironmentSpec


class D4PGNetworks(NamedTuple):
  """Pure init/apply pairs. policy_pre_tanh(params, o[..., O]) -> u[..., A]; policy_apply = tanh(policy_pre_tanh)
  -> a[..., A] in [-1, 1]; critic_heads(params, o[..., O], a[..., A]) -> logits[..., C, K] of the C =
  ``num_critics`` critics; critic_apply(params, o, a) -> logits[..., K] of their equal-weight mixture (with one
  critic, its own logits); atoms [K] ascending."""
  policy_init: Callable
  policy_pre_tanh: Callable
  policy_apply: Callable
  critic_init: Callable
  critic_apply: Callable
  critic_heads: Callable
  atoms: jnp.ndarray


def mixture_logits(logits):
  """logits[..., C, K] of C categorical distributions -> logits[..., K] of their equal-weight mixture (C = 1: the
  logits themselves): log(mean_c softmax(logits_c)), computed in log space."""
  if logits.shape[-2] == 1:
    return logits[..., 0, :]
  return jax.nn.logsumexp(jax.nn.log_softmax(logits), axis=-2) - jnp.log(logits.shape[-2])


def make_networks(spec: EnvironmentSpec, config: D4PGConfig) -> D4PGNetworks:
  act_dim = spec.act_dim

  def policy_fn(o):
    h = shared.make_torso(config.network, config.policy_hidden_sizes, name="policy_torso")(o)
    # Near-zero final layer (as Acme): the initial policy acts close to 0 and its tanh is not saturated.
    return shared.Linear(act_dim, w_init=hk.initializers.VarianceScaling(1e-4), name="policy_head")(h)

  def critic_fn(o, a):
    x = jnp.concatenate([o, a], axis=-1)
    suffixes = [""] + [f"_{k}" for k in range(1, config.num_critics)]  # one critic keeps its (checkpointed) names
    return jnp.stack([shared.Linear(config.num_atoms, name="critic_head" + k)(
        shared.make_torso(config.network, config.critic_hidden_sizes, name="critic_torso" + k)(x))
        for k in suffixes], axis=-2)

  policy = hk.without_apply_rng(hk.transform(policy_fn))
  critic = hk.without_apply_rng(hk.transform(critic_fn))
  dummy_o = np.zeros((1, spec.obs_dim), np.float32)
  dummy_a = np.zeros((1, act_dim), np.float32)
  return D4PGNetworks(
      policy_init=jax.jit(lambda key: policy.init(key, dummy_o)),
      policy_pre_tanh=policy.apply,
      policy_apply=lambda params, o: jnp.tanh(policy.apply(params, o)),
      critic_init=jax.jit(lambda key: critic.init(key, dummy_o, dummy_a)),
      critic_apply=lambda params, o, a: mixture_logits(critic.apply(params, o, a)),
      critic_heads=critic.apply,
      atoms=jnp.linspace(config.vmin, config.vmax, config.num_atoms),
  )
