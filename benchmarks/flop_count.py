"""Matmul FLOPs of a learner update from its layer sizes, without flags (``benchmarks/update_flops.py`` is the command
line; its docstring says what is counted)."""


def mlp_forward_flops(batch: int, sizes) -> int:
  """2 B sum_l i_l o_l for the dense layers of sizes [in, h1, ..., out]."""
  return sum(2 * batch * i * o for i, o in zip(sizes[:-1], sizes[1:]))


def update_flops(batch, obs_dim, act_dim, hidden, critic_out, num_critics, policy_delay) -> dict:
  """Matmul FLOPs of one update (module docstring), by part."""
  critic = mlp_forward_flops(batch, [obs_dim + act_dim, *hidden, critic_out])
  policy = mlp_forward_flops(batch, [obs_dim, *hidden, act_dim])
  parts = {
      "critic_step": num_critics * 3 * critic,                 # forward + input and weight gradients
      "target": policy + num_critics * critic,                 # target policy, target critics, forward
      "actor_step": (policy + 2 * critic + 2 * policy) / policy_delay,   # one critic: forward + input gradient
  }
  parts["total"] = sum(parts.values())
  return parts


AGENTS = {
    # name: (critic outputs, critics, policy delay)
    "d4pg": (51, 1, 1),
    "d4pg_d2": (51, 1, 2),
    "sbx_td3": (1, 2, 2),
}
