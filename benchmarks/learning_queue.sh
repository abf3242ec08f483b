#!/usr/bin/env bash
# Runs the learning benchmark's runs one after another on one core, resuming any run that has a checkpoint.
#   bash benchmarks/learning_queue.sh AGENT SEED TASK [TASK...]
# Each run: the recipe (--preset=control), 100k frames, 10 evaluation episodes every 10k frames, a checkpoint every
# 10k, into runs/learning/TASK/AGENT_neutral_seedSEED (the folder benchmarks/learning.py reads; LEARNING_RUNS to
# move it). A run whose
# eval_report.json exists is finished and skipped, so the queue is safe to restart after the session ends. Start one
# queue per core, in the background: nohup bash benchmarks/learning_queue.sh d4pg 1 cartpole_swingup > q.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$#" -lt 3 ]; then
  echo "usage: $0 AGENT SEED TASK [TASK...]   (AGENT: d4pg or sdpg)" >&2
  exit 2
fi
agent="$1" seed="$2"
runs="${LEARNING_RUNS:-runs/learning}"
shift 2
export XLA_FLAGS="--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
export MUJOCO_GL=disable JAX_PLATFORMS=cpu
for task in "$@"; do
  workdir="${runs}/${task}/${agent}_neutral_seed${seed}"
  if [ -f "${workdir}/eval_report.json" ]; then
    echo "skip ${workdir}: finished"
    continue
  fi
  resume=()
  if [ -n "$(ls -A "${workdir}/checkpoints" 2>/dev/null)" ]; then
    resume=(--resume)
  elif [ -e "${workdir}" ]; then
    # Stopped before its first checkpoint: nothing to resume, start again (the old folder moves to runs/learning.stopped/).
    mkdir -p "${runs}.stopped" && mv "${workdir}" "${runs}.stopped/${task}_${agent}_seed${seed}_$(date -u +%Y%m%dT%H%M%S)"
  fi
  echo "$(date -u +%FT%TZ) start ${workdir} ${resume[*]}"
  .venv/bin/python launch/run.py --task="${task}" --agent="${agent}" --risk=neutral --seed="${seed}" \
    --preset=control --num_steps=100000 --eval_every=10000 --eval_episodes=10 --checkpoint_every=10000 \
    --workdir="${workdir}" "${resume[@]}"
  echo "$(date -u +%FT%TZ) done ${workdir}"
done
