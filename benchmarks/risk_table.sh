#!/usr/bin/env bash
# The README's one risk trade-off table (issue 16), collected without training from the archived runs of the
# settings it reports: both agents on point_mass_cliff_steep (50k frames, SDPG with n_step=10) and D4PG on
# cheetah_run_graded (200k frames), from benchmarks/results/risk_tradeoff/runs/; SDPG on cheetah_run_graded
# (300k frames, n_step=10,noise_mode=add,quantile_levels=noise), from the two archives of that trial. Arms are
# paired only within one agent's settings and frames (the table's config and frames columns), so the mixed budgets
# never meet. Writes OUT (default benchmarks/results/risk_tradeoff): comparison.csv/md, late.csv/md,
# summary.csv/md, runs.csv, tradeoff.png, learning_curves.png, settings.json, and every run's archive in OUT/runs.
# Usage: bash benchmarks/risk_table.sh   (PY=<python> to choose the interpreter; seconds on a quiet machine, the plots
# most of it)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=${OUT:-benchmarks/results/risk_tradeoff}
SOURCE=benchmarks/results/risk_tradeoff/runs
GRADED_SDPG="benchmarks/results/risk_tradeoff_graded_noise_300k/runs benchmarks/results/risk_tradeoff_graded_noise_300k_neutral/runs"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/cliff" "$tmp/graded"
cp -rp "$SOURCE"/point_mass_cliff_steep_* "$tmp/cliff/"
cp -rp "$SOURCE"/cheetah_run_graded_d4pg_* "$tmp/graded/"
for folder in $GRADED_SDPG; do
  cp -rp "$folder"/cheetah_run_graded_sdpg_* "$tmp/graded/"
done
# An archive holds each run's final 100-episode report. A git checkout does not keep the files' order in time, and
# risk_tradeoff.py re-evaluates a report older than its run's eval_report.json (a run resumed after its report):
# the archives have no checkpoints to evaluate, so their reports are marked as the newer files.
find "$tmp" -path '*/evaluation/report.json' -exec touch {} +
# --num_steps only sets what a run would train to; with --train=false each row reports the frames its run trained.
"$PY" benchmarks/risk_tradeoff.py --tasks=point_mass_cliff_steep,cheetah_run_graded --agents=d4pg,sdpg \
  --risks=neutral,cvar0.1,wang-0.75 --seeds=0,1,2,3,4 --num_steps=50000,200000 \
  --runs="$tmp/cliff,$tmp/graded" --out="$OUT" --train=false
