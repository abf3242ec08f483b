"""benchmarks/flop_count.py: the update's matmul FLOPs, by hand."""
import benchmark_modules  # noqa: E402  (pytest puts tests/ on sys.path)

flop_count = benchmark_modules.load("flop_count.py", "flop_count")


def test_dense_layers_by_hand():
  # [B = 2, 3] -> [2, 4] -> [2, 1]: 2 * 2 * (3 * 4 + 4 * 1) = 64.
  assert flop_count.mlp_forward_flops(2, [3, 4, 1]) == 64


def test_update_parts_by_hand():
  # B = 1, obs 1, action 1, one hidden layer of 2, one critic output, one critic, no delay:
  # critic [2, 2, 1]: 2 (2 * 2 + 2 * 1) = 12; policy [1, 2, 1]: 2 (1 * 2 + 2 * 1) = 8.
  # critic step 3 * 12 = 36; targets 8 + 12 = 20; actor 8 + 2 * 12 + 2 * 8 = 48; total 104.
  c = flop_count.update_flops(1, 1, 1, [2], 1, 1, 1)
  assert (c["critic_step"], c["target"], c["actor_step"], c["total"]) == (36, 20, 48, 104)
  # Two critics and policy delay 2: 72, 8 + 24 = 32, 48 / 2 = 24; total 128.
  c = flop_count.update_flops(1, 1, 1, [2], 1, 2, 2)
  assert (c["critic_step"], c["target"], c["actor_step"], c["total"]) == (72, 32, 24, 128)
