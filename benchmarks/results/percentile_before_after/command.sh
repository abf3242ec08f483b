#!/bin/bash
# Side by side, alternating: the committed update (percentiles in every update) vs the working tree (at log time).
cd "$(git rev-parse --show-toplevel)"
unset XLA_FLAGS
for round in 0 1 2; do
  for side in before after; do
    if [ $side = before ]; then root=/tmp/before; else root=/work/main; fi
    for agent in d4pg sdpg; do
      PYTHONPATH=$root .venv/bin/python $root/benchmarks/loop_speed.py --agents=$agent --preset=control --updates_per_frame=1 --warmup=2500 --steps=2000 --out=/tmp/ba_${side}_${agent}_${round}.json 2>&1 | grep "env steps/s" | sed "s/^/round $round $side: /"
    done
  done
done
.venv/bin/python /tmp/elu_bench.py 2>&1 | grep -v Warn
