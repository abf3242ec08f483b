"""Matmul FLOPs of one learner update, counted from the layer sizes: our D4PG against SBX's TD3, side by side.

  python benchmarks/update_flops.py --out=benchmarks/results/update_flops.json

XLA's cost analysis (``benchmarks/update_bound.py``) counts our updates only, and everything in them (element-wise
work included); this counts the dense layers alone, the same way for both agents, so their ratio says how much of
the throughput gap (``benchmarks/peer_speed.py``) the arithmetic explains. A dense layer [B, i] -> [B, o] costs
2 B i o FLOPs forward, twice that backward when its weights are trained (the input and the weight gradients) and
once that when only the input gradient is needed (the critic inside the actor's loss). Per update, with policy delay
d (the actor and the targets at every d-th update): the critics' forward and backward on the batch, the target
policy and target critics' forward, and 1/d of the actor's step (policy forward, one critic forward, the input
gradient through it, the policy's backward). walker_walk's spec (24-dim observation, 6-dim action), batch 256, the
recipe's 256-256 torsos; D4PG's critic ends in 51 atoms, TD3's two critics in one value each.
"""

from absl import app, flags
from flop_count import AGENTS, update_flops  # noqa: E402  (the benchmarks folder is on sys.path as a script)

FLAGS = flags.FLAGS
flags.DEFINE_integer("batch_size", 256, "Batch size B.")
flags.DEFINE_integer("obs_dim", 24, "Observation size (walker_walk).")
flags.DEFINE_integer("act_dim", 6, "Action size (walker_walk).")
flags.DEFINE_list("hidden", ["256", "256"], "Hidden widths of every network.")
flags.DEFINE_string("out", "", "Write the counts as JSON here (and a .md table beside it).")


def main(argv):
  del argv
  hidden = [int(h) for h in FLAGS.hidden]
  counts = {name: update_flops(FLAGS.batch_size, FLAGS.obs_dim, FLAGS.act_dim, hidden, *spec)
            for name, spec in AGENTS.items()}
  td3 = counts["sbx_td3"]["total"]
  lines = ["| agent | critic step | targets | actor step | total (MFLOP) | / SBX TD3 |", "|---|---|---|---|---|---|"]
  for name, c in counts.items():
    lines.append(f"| {name} | {c['critic_step'] / 1e6:.1f} | {c['target'] / 1e6:.1f} | {c['actor_step'] / 1e6:.1f} | "
                 f"{c['total'] / 1e6:.1f} | {c['total'] / td3:.2f}x |")
  text = "\n".join(lines) + "\n"
  print(text)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    command = (f"python benchmarks/update_flops.py --batch_size={FLAGS.batch_size} --obs_dim={FLAGS.obs_dim} "
               f"--act_dim={FLAGS.act_dim} --hidden={','.join(FLAGS.hidden)}")
    sweep.write_result(FLAGS.out, {"command": command, "counts": counts}, f"Command: `{command}`\n\n" + text)


if __name__ == "__main__":
  app.run(main)
