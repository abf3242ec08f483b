#!/usr/bin/env bash
# Runs the learning benchmark's runs one after another on one core, resuming any run that has a checkpoint.
#   bash benchmarks/learning_queue.sh AGENT SEED TASK [TASK...]
# Each run: the recipe (--preset=control), 100k frames, 10 evaluation episodes every 10k frames, a checkpoint every
# 10k, into runs/learning/TASK/AGENT_neutral_seedSEED (the folder benchmarks/learning.py reads). A finished run is
# skipped and a stopped one resumed, so the queue is safe to restart. Start one queue per core, in the background:
#   nohup bash benchmarks/learning_queue.sh d4pg 1 cartpole_swingup > q.log 2>&1 &
# Environment:
#   LEARNING_RUNS   the sweep folder (default runs/learning)
#   LEARNING_STEPS  frames per run (default 100000); 250000 extends finished 100k runs from their last checkpoint
#   LEARNING_CPU    pin the runs to this core (two queues on two cores: LEARNING_CPU=0 and 1, 1.18x their frames/s)
#   LEARNING_FLAGS  more launch/run.py flags, after the queue's own (so they win), e.g. the ablation's
#                   "--action_repeat=2" or "--config=network=mlp"; give the same ones again when a queue resumes
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$#" -lt 3 ]; then
  echo "usage: $0 AGENT SEED TASK [TASK...]   (AGENT: d4pg or sdpg)" >&2
  exit 2
fi
agent="$1" seed="$2"
runs="${LEARNING_RUNS:-runs/learning}" num_steps="${LEARNING_STEPS:-100000}"
read -r -a extra <<< "${LEARNING_FLAGS:-}"
shift 2
export XLA_FLAGS="--xla_cpu_multi_thread_eigen=false"
# LEARNING_CPU: pin the queue's runs to that core (one queue per core; sdpg_control/experiments/cores.py)
pin=()
if [ -n "${LEARNING_CPU:-}" ]; then
  pin=(taskset -c "${LEARNING_CPU}")
fi
export MUJOCO_GL=disable JAX_PLATFORMS=cpu
for task in "$@"; do
  workdir="${runs}/${task}/${agent}_neutral_seed${seed}"
  # The sweep's own rules (sdpg_control.experiments.sweep.workdir_state): finished, resumable from a checkpoint,
  # short (finished with fewer frames, nothing to extend from) or new (a folder stopped before its first checkpoint
  # is removed, as the sweep does, so launch/run.py can start over in it).
  state="$(.venv/bin/python -c 'import sys; from sdpg_control.experiments import sweep
w, n = sys.argv[1], int(sys.argv[2]); state = sweep.workdir_state(w, n)
if state == "new": sweep.discard_unresumable(w)
print(state)' "${workdir}" "${num_steps}")"
  if [ "${state}" = finished ]; then
    echo "skip ${workdir}: finished"
    continue
  fi
  if [ "${state}" = short ]; then
    echo "skip ${workdir}: it finished with fewer than ${num_steps} frames and has no checkpoint to extend from" >&2
    continue
  fi
  resume=()
  if [ "${state}" = interrupted ]; then
    resume=(--resume)
  fi
  echo "$(date -u +%FT%TZ) start ${workdir} ${resume[*]} ${extra[*]}"
  "${pin[@]}" .venv/bin/python launch/run.py --task="${task}" --agent="${agent}" --risk=neutral --seed="${seed}" \
    --preset=control --num_steps="${num_steps}" --eval_every=10000 --eval_episodes=10 --checkpoint_every=10000 \
    --workdir="${workdir}" "${resume[@]}" "${extra[@]}"
  echo "$(date -u +%FT%TZ) done ${workdir}"
done
