"""Does a risk-averse SDPG agent trade mean return for its lower tail on the risky tasks? Trains, evaluates, tabulates.

  python benchmarks/risk_tradeoff.py --out=benchmarks/results/risk_tradeoff --runs=runs/risk_tradeoff

For every task x risk spec x seed it trains SDPG with ``launch/run.py`` (a normal run folder under ``--runs``), then
evaluates the final policy with ``launch/evaluate.py --episodes=100 --risk=cvar0.1``, and writes to ``--out``:

- ``runs.csv``: one row per run (mean, CVaR-0.1, min, risky events per episode over the evaluation episodes, and
  the critic's CVaR-0.1 at the initial states against the Monte-Carlo CVaR-0.1 of the discounted returns);
- ``summary.csv`` / ``summary.md``: per task x risk, mean and std over seeds of those numbers;
- ``tradeoff.png``: mean return, CVaR-0.1 and risky events per episode, per task and risk spec, seeds as dots;
- ``learning_curves.png``: evaluation return during training, mean over seeds;
- each run's ``config.json``, ``eval.csv``, ``learner.csv``, ``eval_report.json`` and ``evaluation/report.json``
  under ``runs/<run name>/``.

Resumable: a run with a final ``eval_report.json`` of the requested length is not trained again, one with
checkpoints is resumed (``--resume``), and an evaluation already written is reused. Runs go ``--jobs`` at a time.
"""
import concurrent.futures
import json
import os
import platform
import shutil
import subprocess
import sys
import time

from absl import app, flags

from sdpg_control.experiments import sweep

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FLAGS = flags.FLAGS
flags.DEFINE_list("tasks", ["point_mass_risky", "cheetah_run_risky"], "Risky tasks.")
flags.DEFINE_list("risks", ["neutral", "cvar0.1", "wang-0.75"], "Actor risk specs.")
flags.DEFINE_list("seeds", ["0", "1", "2"], "Seeds.")
flags.DEFINE_list("num_steps", ["30000", "30000"], "Training env steps, one per task (or one for all).")
flags.DEFINE_integer("eval_every", 5000, "Env steps between training-time evaluations (10 episodes each).")
flags.DEFINE_integer("episodes", 100, "Evaluation episodes per seed of the final policy.")
flags.DEFINE_string("config", "policy_hidden_sizes=(256,256),critic_hidden_sizes=(256,256),batch_size=128,"
                    "target_update_tau=0.005", "SDPG config overrides (see the results README for why).")
flags.DEFINE_integer("jobs", 2, "Runs at a time.")
flags.DEFINE_string("runs", "runs/risk_tradeoff", "Where the run folders go.")
flags.DEFINE_string("out", "benchmarks/results/risk_tradeoff", "Where the results go.")
flags.DEFINE_bool("train", True, "Train missing runs (False: only collect what is there).")


def run_name(task, risk_spec, seed):
  return f"{task}_{risk_spec}_seed{seed}"


def train_and_evaluate(task, risk_spec, seed, num_steps, log):
  """Trains (or resumes) one run and evaluates it; returns its run folder."""
  workdir = os.path.join(FLAGS.runs, run_name(task, risk_spec, seed))
  python = sys.executable
  if FLAGS.train and sweep.finished_steps(workdir) < num_steps:
    command = [python, os.path.join(ROOT, "launch/run.py"), f"--workdir={workdir}", f"--num_steps={num_steps}"]
    if sweep.has_checkpoint(workdir):
      command.append("--resume")
    else:
      command += [f"--task={task}", f"--risk={risk_spec}", f"--seed={seed}", "--agent=sdpg",
                  f"--eval_every={FLAGS.eval_every}", "--eval_episodes=10", "--checkpoint_every=10000",
                  f"--config={FLAGS.config}"]
    log(" ".join(command))
    with open(os.path.join(FLAGS.runs, run_name(task, risk_spec, seed) + ".log"), "a") as out:
      subprocess.run(command, check=True, stdout=out, stderr=subprocess.STDOUT)
  report_path = os.path.join(workdir, "evaluation", "report.json")
  fresh = os.path.exists(report_path) and os.path.getmtime(report_path) >= os.path.getmtime(
      os.path.join(workdir, "eval_report.json"))
  if fresh:
    with open(report_path) as f:
      fresh = "predicted_cvar0.1" in json.load(f)["critic"]
  if os.path.exists(os.path.join(workdir, "eval_report.json")) and not fresh:
    command = [python, os.path.join(ROOT, "launch/evaluate.py"), f"--workdir={workdir}",
               f"--episodes={FLAGS.episodes}", f"--seed={1000 + int(seed)}", "--risk=cvar0.1"]
    log(" ".join(command))
    with open(os.path.join(FLAGS.runs, run_name(task, risk_spec, seed) + ".log"), "a") as out:
      subprocess.run(command, check=True, stdout=out, stderr=subprocess.STDOUT)
  return workdir


def collect(task, risk_spec, seed, workdir):
  with open(os.path.join(workdir, "evaluation", "report.json")) as f:
    report = json.load(f)
  stats, events = report["stats"], report.get("risk_events", {})
  return {"task": task, "risk": risk_spec, "seed": int(seed), "env_steps": sweep.finished_steps(workdir),
          "episodes": report["num_episodes"], "return_mean": stats["mean"]["value"],
          "return_cvar_0.1": stats["cvar_0.1"]["value"], "return_min": stats["min"]["value"],
          "risk_events_per_episode": events.get("per_episode_mean", float("nan")),
          "episodes_with_risk_event": events.get("episodes_with_any", float("nan")),
          # The critic's view at the initial states, against the Monte-Carlo discounted returns from them.
          "critic_predicted_cvar_0.1": report["critic"]["predicted_cvar0.1"],
          "monte_carlo_discounted_cvar_0.1": report["critic"]["monte_carlo_cvar0.1"]}


METRICS = ["return_mean", "return_cvar_0.1", "return_min", "risk_events_per_episode", "episodes_with_risk_event",
           "critic_predicted_cvar_0.1", "monte_carlo_discounted_cvar_0.1"]


def summarise(rows):
  import numpy as np
  summary = []
  for task in FLAGS.tasks:
    for risk_spec in FLAGS.risks:
      group = [r for r in rows if r["task"] == task and r["risk"] == risk_spec]
      if not group:
        continue
      entry = {"task": task, "risk": risk_spec, "seeds": len(group), "env_steps": group[0]["env_steps"]}
      for metric in METRICS:
        values = np.array([r[metric] for r in group], np.float64)
        entry[f"{metric}_mean"] = float(values.mean())
        entry[f"{metric}_std"] = float(values.std(ddof=1)) if len(values) > 1 else 0.0
      summary.append(entry)
  return summary


def write_markdown(path, summary):
  lines = ["| task | risk | seeds | env steps | mean return | CVaR-0.1 | min | risky events / episode | "
           "episodes with an event | critic's CVaR-0.1 at s_0 | Monte-Carlo discounted CVaR-0.1 |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
  for s in summary:
    cell = lambda m, fmt: f"{s[m + '_mean']:{fmt}} ± {s[m + '_std']:{fmt}}"
    lines.append(f"| {s['task']} | {s['risk']} | {s['seeds']} | {s['env_steps']} | {cell('return_mean', '.1f')} | "
                 f"{cell('return_cvar_0.1', '.1f')} | {cell('return_min', '.1f')} | "
                 f"{cell('risk_events_per_episode', '.2f')} | {cell('episodes_with_risk_event', '.2f')} | "
                 f"{cell('critic_predicted_cvar_0.1', '.1f')} | {cell('monte_carlo_discounted_cvar_0.1', '.1f')} |")
  sweep.atomic_write(path, "\n".join(lines) + "\n")


def plot(rows, out):
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import numpy as np
  tasks = [t for t in FLAGS.tasks if any(r["task"] == t for r in rows)]
  panels = [("return_mean", "mean return"), ("return_cvar_0.1", "CVaR-0.1 of return"),
            ("risk_events_per_episode", "risky events / episode")]
  fig, axes = plt.subplots(len(tasks), len(panels), figsize=(4 * len(panels), 3.2 * len(tasks)), squeeze=False)
  for i, task in enumerate(tasks):
    for j, (metric, label) in enumerate(panels):
      ax = axes[i, j]
      for k, risk_spec in enumerate(FLAGS.risks):
        values = [r[metric] for r in rows if r["task"] == task and r["risk"] == risk_spec]
        if values:
          ax.bar(k, np.mean(values), color=f"C{k}", alpha=0.6)
          ax.scatter(np.full(len(values), k), values, color="k", s=12, zorder=3)
      ax.set_xticks(range(len(FLAGS.risks)), FLAGS.risks)
      ax.set_title(f"{task}: {label}", fontsize=9)
  fig.tight_layout()
  fig.savefig(os.path.join(out, "tradeoff.png"), dpi=100)
  plt.close(fig)

  fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 3.5), squeeze=False)
  for i, task in enumerate(tasks):
    ax = axes[0, i]
    for k, risk_spec in enumerate(FLAGS.risks):
      folders = [os.path.join(out, "runs", run_name(task, risk_spec, seed)) for seed in FLAGS.seeds]
      curves = [sweep.read_curve(f) for f in folders if os.path.exists(os.path.join(f, "eval.csv"))]
      if curves:
        n = min(len(c[0]) for c in curves)
        steps = curves[0][0][:n]
        values = np.stack([c[1][:n] for c in curves])
        ax.plot(steps, values.mean(0), color=f"C{k}", label=risk_spec)
        ax.fill_between(steps, values.min(0), values.max(0), color=f"C{k}", alpha=0.15)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("evaluation return (10 episodes)")
    ax.set_title(task)
    ax.legend()
  fig.tight_layout()
  fig.savefig(os.path.join(out, "learning_curves.png"), dpi=100)
  plt.close(fig)


def main(argv):
  del argv
  steps = [int(s) for s in FLAGS.num_steps]
  if len(steps) == 1:
    steps = steps * len(FLAGS.tasks)
  if len(steps) != len(FLAGS.tasks):
    raise app.UsageError(f"--num_steps has {len(steps)} values for {len(FLAGS.tasks)} tasks")
  os.makedirs(FLAGS.runs, exist_ok=True)
  os.makedirs(FLAGS.out, exist_ok=True)
  start = time.time()

  def log(message):
    print(f"[{time.time() - start:7.0f} s] {message}", flush=True)

  jobs = [(task, risk_spec, seed, n) for task, n in zip(FLAGS.tasks, steps)
          for seed in FLAGS.seeds for risk_spec in FLAGS.risks]
  done = {}
  with concurrent.futures.ThreadPoolExecutor(FLAGS.jobs) as pool:
    futures = {pool.submit(train_and_evaluate, *job, log): job for job in jobs}
    for future in concurrent.futures.as_completed(futures):
      job = futures[future]
      try:
        done[job] = future.result()
        log(f"done {run_name(*job[:3])}")
      except subprocess.CalledProcessError as e:
        log(f"FAILED {run_name(*job[:3])}: {e} (see {FLAGS.runs}/{run_name(*job[:3])}.log)")
  rows = []
  for job in jobs:
    if job not in done or not os.path.exists(os.path.join(done[job], "evaluation", "report.json")):
      continue
    task, risk_spec, seed, _ = job
    workdir = done[job]
    rows.append(collect(task, risk_spec, seed, workdir))
    target = os.path.join(FLAGS.out, "runs", run_name(task, risk_spec, seed))
    os.makedirs(os.path.join(target, "evaluation"), exist_ok=True)
    for name in ["config.json", "eval.csv", "learner.csv", "eval_report.json",
                 os.path.join("evaluation", "report.json")]:
      shutil.copyfile(os.path.join(workdir, name), os.path.join(target, name))
  if not rows:
    log("no finished runs")
    return
  sweep.write_csv(os.path.join(FLAGS.out, "runs.csv"), rows)
  summary = summarise(rows)
  sweep.write_csv(os.path.join(FLAGS.out, "summary.csv"), summary)
  write_markdown(os.path.join(FLAGS.out, "summary.md"), summary)
  plot(rows, FLAGS.out)
  with open(os.path.join(FLAGS.out, "settings.json"), "w") as f:
    import jax
    json.dump({"command": " ".join(["python"] + sys.argv), "tasks": FLAGS.tasks, "risks": FLAGS.risks,
               "seeds": FLAGS.seeds, "num_steps": steps, "config": FLAGS.config, "episodes": FLAGS.episodes,
               "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.platform()}",
               "python": platform.python_version(), "jax": jax.__version__,
               "date": time.strftime("%Y-%m-%d")}, f, indent=2)
  log(f"wrote {FLAGS.out}")


if __name__ == "__main__":
  app.run(main)
