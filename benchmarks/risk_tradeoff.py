"""Do risk-averse agents trade mean return for their lower tail on the risky tasks? Trains, evaluates, compares.

  python benchmarks/risk_tradeoff.py          # issue 16's demonstration at the recipe; resumable

For every task x agent x risk spec x seed it trains with ``launch/run.py`` (a normal run folder under ``--runs``, the
recipe's defaults unless ``--sdpg_config`` / ``--d4pg_config`` say otherwise), then evaluates the final policy with
``launch/evaluate.py --episodes=100 --risk=cvar0.1``, and writes to ``--out``:

- ``runs.csv``: one row per run (mean, CVaR-0.1, min, risky events per episode over the evaluation episodes, and
  the critic's CVaR-0.1 at the initial states against the Monte-Carlo CVaR-0.1 of the discounted returns);
- ``summary.csv`` / ``summary.md``: per task x agent x risk (and settings and frames trained), mean and std over
  seeds;
- ``comparison.csv`` / ``comparison.md``: per task x agent x risk-averse spec x metric (return_mean,
  return_cvar_0.1, risk_events_per_episode), the difference risk-averse minus neutral (mean over the seeds both
  have, paired by seed, only between runs of the same settings and frames: the ``frames`` column) and its 95%
  bootstrap interval over seeds (:func:`paired_bootstrap`);
- ``conditioned.csv`` / ``conditioned.md`` (with a risk range and fixed arms at its levels): each level of the
  conditioned actor against the fixed-level arm trained at it (``cvar0.25`` at 0.25; ``neutral`` at CVaR's level 1),
  the fixed arm's 95% bootstrap interval over seeds, a verdict, whether each curve is monotone in the level, and the
  conditioned run's training time over its seed's fixed-level runs (train.csv's ``episode_seconds``);
  ``conditioned.png``: the trade-off curve, CVaR-0.1 and risky events against the level, the fixed arms beside it;
- ``late.csv`` / ``late.md``: the same comparison on each run's training-time evaluations (``eval.csv``) from
  ``--late_from`` of its frames on, averaged: where a policy spent the late part of training, not its last snapshot;
- ``tradeoff.png``: mean against CVaR-0.1 of each run's evaluation returns, one marker per seed and risk, a panel
  per task and agent; ``learning_curves.png``: evaluation return during training, mean and range over seeds;
- each run's ``config.json``, ``eval.csv``, ``learner.csv``, ``eval_report.json`` and ``evaluation/report.json``
  under ``runs/<run name>/``.

A risk range among ``--risks`` (issue 17: one actor conditioned on the level, e.g. ``cvar:0.05..1``) is evaluated at
each of ``--levels`` (``evaluate.py --risk_levels``, the same 100 episodes per level) and gives one row per level,
named ``<range>@<level>``, compared with the neutral arm like any other; ``cvar:0.05..1~log`` and ``~uniform`` train
the range with that level sampling (``launch/run.py --level_sampling``; without ``~``, run.py's default ``auto``),
``~logfeature`` feeds the level on the log scale (``--level_feature=log``); options combine, ``cvar:0.05..1~log~logfeature``.
Issue 17's comparison:

  python benchmarks/risk_tradeoff.py --risks=neutral,cvar0.1,cvar0.25,cvar:0.05..1 --levels=0.1,0.25,1

Resumable: a run with a final ``eval_report.json`` of the requested length is not trained again, one with
checkpoints is resumed (``--resume``), one that died before its first checkpoint is started over, and an evaluation
already written is reused. Runs go ``--jobs`` at a time, each pinned to its own core (``--pin``).
The earlier SDPG-only result (before the recipe) is in ``benchmarks/results/risk_tradeoff_before_recipe/``.
"""
import concurrent.futures
import json
import os
import platform
import shutil
import subprocess
import sys
import time

import numpy as np
from absl import app, flags

from sdpg_control.experiments import cores, sweep

from tradeoff_stats import (agent_label, arm_key, collect, compare, comparison_markdown,  # noqa: E402
                            conditioned_markdown, conditioned_vs_fixed, is_range, level_curves, level_spec, per_task,
                            read_csv, late_rows, split_arm, split_level, training_cost)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FLAGS = flags.FLAGS
flags.DEFINE_list("tasks", ["point_mass_cliff", "cheetah_run_risky"],
                "Risky tasks (the demonstration: the cliff's continuous trade-off, and a locomotion task).")
flags.DEFINE_list("agents", ["sdpg", "d4pg"], "Agents.")
flags.DEFINE_list("risks", ["neutral", "cvar0.1", "wang-0.75"], "Actor risk specs; the first is the baseline.")
flags.DEFINE_list("seeds", ["0", "1", "2", "3", "4"], "Seeds.")
flags.DEFINE_list("num_steps", ["100000"], "Training frames, one per task (or one for all).")
flags.DEFINE_integer("eval_every", 10000, "Frames between training-time evaluations (10 episodes each).")
flags.DEFINE_integer("episodes", 100, "Evaluation episodes per seed of the final policy.")
flags.DEFINE_string("sdpg_config", "", "SDPG config overrides (launch/run.py --config); empty: the recipe.")
flags.DEFINE_string("d4pg_config", "", "D4PG config overrides; empty: the recipe.")
flags.DEFINE_integer("action_repeat", None, "launch/run.py --action_repeat for new runs (default: the recipe's, 1). "
                     "The results of 2026-12-22 and before were trained at 2, the recipe's value then: give 2 to add "
                     "seeds to them.")
flags.DEFINE_list("levels", ["0.1", "0.25", "1"], "Levels at which a risk range's conditioned actor is evaluated.")
flags.DEFINE_integer("jobs", 2, "Runs at a time.")
flags.DEFINE_bool("pin", True, "Pin each of the --jobs runs to its own core (when 2 <= --jobs <= the cores; "
                  "sdpg_control/experiments/cores.py: 1.18x the frames/s of two free runs on 2 cores).")
flags.DEFINE_integer("bootstrap", 10000, "Bootstrap resamples of the seeds for the comparison's intervals.")
flags.DEFINE_list("runs", ["runs/risk_tradeoff_recipe"], "Where the run folders go: one folder, or one per task "
                  "(to collect tasks trained in separate sweeps into one comparison).")
flags.DEFINE_string("out", "benchmarks/results/risk_tradeoff", "Where the results go.")
flags.DEFINE_bool("train", True, "Train missing runs (False: only collect what is there).")
flags.DEFINE_float("late_from", 0.6, "late.csv / late.md: the same comparison on each run's training-time "
                   "evaluations at or after this fraction of its frames, averaged (tradeoff_stats.late_rows).")

METRICS = ["return_mean", "return_cvar_0.1", "return_min", "risk_events_per_episode", "episodes_with_risk_event",
           "train_seconds", "critic_predicted_cvar_0.1", "critic_pooled_cvar_0.1", "monte_carlo_discounted_cvar_0.1",
           "monte_carlo_bootstrapped_cvar_0.1"]


def run_name(task, agent, risk_spec, seed):
  return f"{task}_{agent}_{risk_spec}_seed{seed}"


def train_and_evaluate(task, agent, risk_spec, seed, num_steps, runs, log, pool=None):
  """Trains (or resumes) one run in the folder ``runs`` and evaluates it, on a core of ``pool`` (a
  ``cores.CorePool``; None: not pinned); returns its run folder."""
  if pool is not None:
    with pool.core() as core:
      return _train_and_evaluate(task, agent, risk_spec, seed, num_steps, runs,
                                 lambda message: log(message if core is None else f"[core {core}] {message}"),
                                 cores.preexec(core))
  return _train_and_evaluate(task, agent, risk_spec, seed, num_steps, runs, log, None)


def _train_and_evaluate(task, agent, risk_spec, seed, num_steps, runs, log, preexec_fn):
  name = run_name(task, agent, risk_spec, seed)
  workdir = os.path.join(runs, name)
  python = sys.executable
  if FLAGS.train and sweep.finished_steps(workdir) < num_steps:
    command = [python, os.path.join(ROOT, "launch/run.py"), f"--workdir={workdir}", f"--num_steps={num_steps}"]
    if sweep.has_checkpoint(workdir):
      command.append("--resume")
    else:
      if sweep.discard_unresumable(workdir):
        log(f"{name} died before its first checkpoint: starting it over")
      overrides = FLAGS.sdpg_config if agent == "sdpg" else FLAGS.d4pg_config
      spec, arm_flags = split_arm(risk_spec)
      command += [f"--task={task}", f"--risk={spec}", f"--seed={seed}", f"--agent={agent}",
                  f"--eval_every={FLAGS.eval_every}", "--eval_episodes=10", "--checkpoint_every=10000"]
      command += [f"--config={overrides}"] if overrides else []
      command += [f"--action_repeat={FLAGS.action_repeat}"] if FLAGS.action_repeat is not None else []
      command += [f"--{name}={value}" for name, value in arm_flags.items()]
    log(" ".join(command))
    with open(os.path.join(runs, name + ".log"), "a") as out:
      subprocess.run(command, check=True, stdout=out, stderr=subprocess.STDOUT, preexec_fn=preexec_fn)
  report_path = os.path.join(workdir, "evaluation", "report.json")
  fresh = os.path.exists(report_path) and os.path.getmtime(report_path) >= os.path.getmtime(
      os.path.join(workdir, "eval_report.json"))
  if fresh:
    with open(report_path) as f:
      report = json.load(f)
    fresh = "predicted_cvar0.1" in report["critic"] and report["num_episodes"] == FLAGS.episodes
    if is_range(risk_spec):
      levels_path = os.path.join(workdir, "evaluation", "risk_levels.csv")
      fresh = fresh and os.path.exists(levels_path) and sorted(
          float(r["level"]) for r in read_csv(levels_path)) == sorted(float(v) for v in FLAGS.levels)
  if os.path.exists(os.path.join(workdir, "eval_report.json")) and not fresh:
    command = [python, os.path.join(ROOT, "launch/evaluate.py"), f"--workdir={workdir}",
               f"--episodes={FLAGS.episodes}", f"--seed={1000 + int(seed)}"]
    # A conditioned actor: its report at the range's name at level 0.1 (there cvar0.1) and every --levels value.
    command += ([f"--risk={level_spec(risk_spec, '0.1')}", f"--risk_levels={','.join(FLAGS.levels)}"]
                if is_range(risk_spec) else ["--risk=cvar0.1"])
    log(" ".join(command))
    with open(os.path.join(runs, name + ".log"), "a") as out:
      subprocess.run(command, check=True, stdout=out, stderr=subprocess.STDOUT, preexec_fn=preexec_fn)
  return workdir


def archive(job, workdir):
  """Copies one finished run's small files (no checkpoints) to ``--out``/runs/<run name>/, so that a sweep cut off
  later keeps what it finished."""
  task, agent, risk_spec, seed, _, _ = job
  target = os.path.join(FLAGS.out, "runs", run_name(task, agent, risk_spec, seed))
  os.makedirs(os.path.join(target, "evaluation"), exist_ok=True)
  for name in ["config.json", "train.csv", "eval.csv", "learner.csv", "eval_report.json",
               os.path.join("evaluation", "report.json")] + ([os.path.join("evaluation", "risk_levels.csv")]
                                                             if is_range(risk_spec) else []):
    if os.path.exists(os.path.join(workdir, name)):   # learner.csv only once a row was due
      shutil.copyfile(os.path.join(workdir, name), os.path.join(target, name))


def late_markdown(late, comparison) -> str:
  """late.md: the window, then the late comparison's table (comparison.md's columns)."""
  windows = sorted({(r["from_frames"], r["to_frames"], r["evaluations"]) for r in late})
  head = ("Late training (`--late_from`): each run's training-time evaluations (10 episodes each; CVaR-0.1 of 10 "
          "episodes is the worst one) averaged over frames " + ", ".join(f"{a}-{b} ({n} evaluations)"
                                                                       for a, b, n in windows) + ".\n\n")
  return head + comparison_markdown(comparison)


def summarise(rows):
  summary = []
  # one entry per arm (arm_key: settings and frames too): runs trained to different frames are never averaged together
  for key in sorted({arm_key(r) for r in rows}):
    group = [r for r in rows if arm_key(r) == key]
    entry = {"task": key[0], "agent": key[1], "config": key[2], "risk": key[4], "seeds": len(group),
             "env_steps": key[3]}
    for metric in METRICS:
      values = np.array([r[metric] for r in group], np.float64)
      entry[f"{metric}_mean"] = float(values.mean())
      entry[f"{metric}_std"] = float(values.std(ddof=1)) if len(values) > 1 else 0.0
    summary.append(entry)
  return summary


def summary_markdown(summary) -> str:
  lines = ["| task | agent | risk | seeds | frames | mean return | CVaR-0.1 | min | risky events / episode | "
           "episodes with an event | critic's CVaR-0.1 at s_0 (mean over states) | critic's pooled CVaR-0.1 | "
           "Monte-Carlo discounted CVaR-0.1 | the same with the rest past the time limit |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
  for s in summary:
    cell = lambda m, fmt: f"{s[m + '_mean']:{fmt}} ± {s[m + '_std']:{fmt}}"
    lines.append(f"| {s['task']} | {agent_label(s)} | {s['risk']} | {s['seeds']} | {s['env_steps']} | "
                 f"{cell('return_mean', '.1f')} | {cell('return_cvar_0.1', '.1f')} | {cell('return_min', '.1f')} | "
                 f"{cell('risk_events_per_episode', '.2f')} | {cell('episodes_with_risk_event', '.2f')} | "
                 f"{cell('critic_predicted_cvar_0.1', '.1f')} | {cell('critic_pooled_cvar_0.1', '.1f')} | "
                 f"{cell('monte_carlo_discounted_cvar_0.1', '.1f')} | "
                 f"{cell('monte_carlo_bootstrapped_cvar_0.1', '.1f')} |")
  return "\n".join(lines) + "\n"


def plot(rows, out):
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  tasks = [t for t in FLAGS.tasks if any(r["task"] == t for r in rows)]
  agents = [a for a in FLAGS.agents if any(r["agent"] == a for r in rows)]
  markers = "osD^vP*Xhp"
  fig, axes = plt.subplots(len(tasks), len(agents), figsize=(4.5 * len(agents), 3.6 * len(tasks)), squeeze=False)
  for i, task in enumerate(tasks):
    for j, agent in enumerate(agents):
      ax = axes[i, j]
      panel = [r for r in rows if (r["task"], r["agent"]) == (task, agent)]
      configs = list(dict.fromkeys(r.get("config", "") for r in panel))
      # fixed specs and <range>@<level> in order; each arm's settings named in the title, or per arm if they differ
      arms = list(dict.fromkeys((r["risk"], r.get("config", "")) for r in panel))
      for k, (label, config) in enumerate(arms):
        group = [r for r in panel if (r["risk"], r.get("config", "")) == (label, config)]
        for r in group:
          ax.scatter(r["return_mean"], r["return_cvar_0.1"], color=f"C{k}", marker=markers[r["seed"] % 10], s=30,
                     label=(label if len(configs) == 1 else f"{label} ({config or 'recipe'})") if r is group[0]
                     else None)
      ax.set_xlabel("mean return (100 episodes)")
      ax.set_ylabel("CVaR-0.1 of return")
      shown = agent_label({"agent": agent, "config": configs[0]}) if len(configs) == 1 else agent
      frames = "/".join(f"{n // 1000}k" for n in sorted({r["env_steps"] for r in panel}))   # its runs' budgets
      ax.set_title(f"{task}" + (f", {frames} frames" if frames else "") + f" (marker: seed)\n{shown}", fontsize=9)
      if ax.collections:   # this panel got a scatter
        ax.legend(fontsize=8)
      else:
        ax.text(0.5, 0.5, "no finished runs", ha="center", va="center", transform=ax.transAxes)
  fig.tight_layout()
  fig.savefig(os.path.join(out, "tradeoff.png"), dpi=100)
  plt.close(fig)

  fig, axes = plt.subplots(len(tasks), len(agents), figsize=(4.5 * len(agents), 3.3 * len(tasks)), squeeze=False)
  for i, task in enumerate(tasks):
    for j, agent in enumerate(agents):
      ax = axes[i, j]
      for k, risk_spec in enumerate(FLAGS.risks):
        folders = [os.path.join(out, "runs", run_name(task, agent, risk_spec, s)) for s in FLAGS.seeds]
        curves = [sweep.read_curve(f) for f in folders if os.path.exists(os.path.join(f, "eval.csv"))]
        if curves:
          n = min(len(c[0]) for c in curves)
          steps, values = curves[0][0][:n], np.stack([c[1][:n] for c in curves])
          ax.plot(steps, values.mean(0), color=f"C{k}", label=risk_spec)
          ax.fill_between(steps, values.min(0), values.max(0), color=f"C{k}", alpha=0.15)
      ax.set_xlabel("frames")
      ax.set_ylabel("evaluation return (10 episodes)")
      ax.set_title(f"{task}, {agent}", fontsize=9)
      if ax.lines:   # this panel got a curve
        ax.legend(fontsize=8)
      else:
        ax.text(0.5, 0.5, "no finished runs", ha="center", va="center", transform=ax.transAxes)
  fig.tight_layout()
  fig.savefig(os.path.join(out, "learning_curves.png"), dpi=100)
  plt.close(fig)


def plot_conditioned(rows, check, out):
  """conditioned.png: per task x agent x conditioned arm, CVaR-0.1 and risky events per episode against the level:
  each seed's conditioned actor (dots) and their mean (line), and each fixed-level arm's mean over seeds with its 95%
  bootstrap interval (error bars, from :func:`conditioned_vs_fixed`)."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  keys = sorted({(c["task"], c["agent"], c["conditioned"]) for c in check})
  metrics = [("return_cvar_0.1", "CVaR-0.1 of return"), ("risk_events_per_episode", "risky events / episode")]
  fig, axes = plt.subplots(len(keys), 2, figsize=(9, 3.4 * len(keys)), squeeze=False)
  for i, (task, agent, arm) in enumerate(keys):
    mine = [(split_level(r["risk"])[1], r) for r in rows
            if (r["task"], r["agent"]) == (task, agent) and split_level(r["risk"])[0] == arm]
    levels = sorted({lv for lv, _ in mine})
    for j, (metric, label) in enumerate(metrics):
      ax = axes[i, j]
      for lv, r in mine:
        ax.scatter(lv, r[metric], color="C0", s=12, alpha=0.5)
      means = [np.mean([r[metric] for lv, r in mine if lv == level]) for level in levels]
      ax.plot(levels, means, color="C0", marker="o", label=f"conditioned {arm} (dots: seeds)")
      fixed = sorted((c for c in check if (c["task"], c["agent"], c["conditioned"], c["metric"]) ==
                      (task, agent, arm, metric)), key=lambda c: c["level"])
      if fixed:
        lv = np.array([c["level"] for c in fixed])
        mean = np.array([c["fixed_mean"] for c in fixed])
        err = np.array([mean - [c["fixed_ci_low"] for c in fixed], [c["fixed_ci_high"] for c in fixed] - mean])
        ax.errorbar(lv * 1.04, mean, yerr=err, color="C3", fmt="s", capsize=3,
                    label="fixed-level arms (" + ", ".join(c["fixed"] for c in fixed) + "), 95% interval")
      ax.set_xscale("log")
      ax.set_xlabel("risk level (CVaR's alpha)")
      ax.set_ylabel(label)
      ax.set_title(f"{task}, {agent}", fontsize=9)
      ax.legend(fontsize=7)
  fig.tight_layout()
  fig.savefig(os.path.join(out, "conditioned.png"), dpi=100)
  plt.close(fig)


def main(argv):
  del argv
  try:
    steps = [int(s) for s in per_task(FLAGS.num_steps, FLAGS.tasks, "--num_steps")]
    folders = per_task(FLAGS.runs, FLAGS.tasks, "--runs")
    for risk_spec in FLAGS.risks:
      split_arm(risk_spec)
    if not 0.0 <= FLAGS.late_from <= 1.0:
      raise ValueError(f"--late_from={FLAGS.late_from}: must lie in [0, 1] (a fraction of each run's frames)")
  except ValueError as e:
    raise app.UsageError(str(e))
  unknown = sorted(set(FLAGS.agents) - {"sdpg", "d4pg"})
  if unknown:
    raise app.UsageError(f"--agents: unknown {unknown}; allowed: sdpg, d4pg")
  for folder in folders:
    os.makedirs(folder, exist_ok=True)
  os.makedirs(FLAGS.out, exist_ok=True)
  start = time.time()

  def log(message):
    print(f"[{time.time() - start:7.0f} s] {message}", flush=True)

  # Seed-major, so that a stopped sweep has whole seeds of every arm to compare.
  jobs = [(task, agent, risk_spec, seed, n, runs) for seed in FLAGS.seeds
          for task, n, runs in zip(FLAGS.tasks, steps, folders) for agent in FLAGS.agents for risk_spec in FLAGS.risks]
  done = {}
  with concurrent.futures.ThreadPoolExecutor(FLAGS.jobs) as pool:
    cpus = cores.CorePool(FLAGS.jobs) if FLAGS.pin else None
    futures = {pool.submit(train_and_evaluate, *job, log, cpus): job for job in jobs}
    for future in concurrent.futures.as_completed(futures):
      job = futures[future]
      try:
        done[job] = future.result()
        if os.path.exists(os.path.join(done[job], "evaluation", "report.json")):
          archive(job, done[job])   # now, not only at the end: a sweep cut off keeps its finished runs
        log(f"done {run_name(*job[:4])}")
      except subprocess.CalledProcessError as e:
        log(f"FAILED {run_name(*job[:4])}: {e} (see {job[5]}/{run_name(*job[:4])}.log)")
  rows, late = [], []
  for job in jobs:
    if job not in done or not os.path.exists(os.path.join(done[job], "evaluation", "report.json")):
      continue
    task, agent, risk_spec, seed, _, _ = job
    workdir = done[job]
    rows.extend(collect(task, agent, risk_spec, seed, workdir))
    late.extend(late_rows(task, agent, risk_spec, seed, workdir, FLAGS.late_from))
  if not rows:
    log("no finished runs")
    return
  late_comparison = compare(late, FLAGS.risks[0], num_resamples=FLAGS.bootstrap) if late else []
  if late_comparison:   # where each policy spent the late part of training, not only its last snapshot
    sweep.write_csv(os.path.join(FLAGS.out, "late.csv"), late_comparison)
    sweep.atomic_write(os.path.join(FLAGS.out, "late.md"), late_markdown(late, late_comparison))
  sweep.write_csv(os.path.join(FLAGS.out, "runs.csv"), rows)
  summary = summarise(rows)
  sweep.write_csv(os.path.join(FLAGS.out, "summary.csv"), summary)
  sweep.atomic_write(os.path.join(FLAGS.out, "summary.md"), summary_markdown(summary))
  comparison = compare(rows, FLAGS.risks[0], num_resamples=FLAGS.bootstrap)
  if comparison:
    sweep.write_csv(os.path.join(FLAGS.out, "comparison.csv"), comparison)
    sweep.atomic_write(os.path.join(FLAGS.out, "comparison.md"), comparison_markdown(comparison))
  check = conditioned_vs_fixed(rows, num_resamples=FLAGS.bootstrap)
  if check:   # issue 17: each conditioned level against the fixed-level arm trained at it
    sweep.write_csv(os.path.join(FLAGS.out, "conditioned.csv"), check)
    sweep.atomic_write(os.path.join(FLAGS.out, "conditioned.md"), conditioned_markdown(check, level_curves(check),
                                                                                   training_cost(rows)))
    plot_conditioned(rows, check, FLAGS.out)
  plot(rows, FLAGS.out)
  import jax
  sweep.atomic_write(os.path.join(FLAGS.out, "settings.json"), json.dumps(
      {"command": " ".join(["python"] + sys.argv), "runs": folders, "tasks": FLAGS.tasks, "agents": FLAGS.agents,
       "risks": FLAGS.risks,
       "seeds": FLAGS.seeds, "num_steps": steps, "sdpg_config": FLAGS.sdpg_config, "d4pg_config": FLAGS.d4pg_config,
       "episodes": FLAGS.episodes, "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.platform()}",
       "python": platform.python_version(), "jax": jax.__version__, "date": time.strftime("%Y-%m-%d")}, indent=2))
  log(f"wrote {FLAGS.out}")


if __name__ == "__main__":
  app.run(main)
