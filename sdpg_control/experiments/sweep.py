"""Experiment sweeps on Ray: a grid of ordinary training runs, one Ray task (one CPU) each, resumable, summarised.

Each trial is a normal run folder (``config.json``, CSVs, checkpoints, ``eval_report.json``) at
``<sweep_dir>/<task>/<agent>_<risk>_seed<seed>``, trained in-process by a Ray worker with
:class:`~sdpg_control.experiments.run_experiment.Experiment`. Re-running a sweep:

- a trial whose ``eval_report.json`` reached ``num_steps`` is *skipped* (not even sent to Ray);
- a trial with checkpoints is *resumed* from its latest one (so a larger ``num_steps`` extends it);
- a trial with neither (it died before its first checkpoint) is started again from scratch.

A trial that raises is reported (``failed``, with its error) and the others go on. ``summarise`` reads the finished
trials' reports into a table (mean and std over seeds of the final evaluation's mean return and CVaR-0.1, per task x
agent x risk) and a plot of the learning curves with a band over seeds.

Ray is an optional dependency (``pip install .[distributed]``); it is imported only when a sweep runs.
"""
import csv
import dataclasses
import json
import os
import shutil
import time
from typing import Callable, Optional, Sequence

import numpy as np

from sdpg_control.experiments import local_ray
from sdpg_control.experiments.builder import AgentBuilder
from sdpg_control.experiments.config import ExperimentConfig

# The environment of a trial. XLA's single-thread flag is kept, but in jax 0.10 it does not bound the process's
# threads: only its CPU affinity does (``cores``; the launchers that run one process per core pin them). XLA reads
# its flags up to the first token that is not a ``--flag``, so nothing else belongs in this string (the
# ``intra_op_parallelism_threads=1`` once here, a TensorFlow option, silently dropped every XLA flag after it).
SINGLE_THREAD_ENV = {"XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false", "MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"}


@dataclasses.dataclass(frozen=True)
class Trial:
  """One run of a sweep. ``builder_factory`` must pickle (e.g. ``functools.partial(agents.make_builder, ...)``)."""
  experiment: ExperimentConfig
  builder_factory: Callable[[], AgentBuilder]
  workdir: str

  @property
  def name(self) -> str:
    e = self.experiment
    return f"{e.task}/{run_name(e.agent, e.risk, e.seed)}"


def run_name(agent: str, risk_spec, seed: int) -> str:
  """A trial's folder name inside its task's folder: ``<agent>_<risk>_seed<k>``."""
  return f"{agent}_{risk_spec}_seed{seed}"


def trial_dir(sweep_dir: str, experiment: ExperimentConfig) -> str:
  return os.path.join(sweep_dir, experiment.task, run_name(experiment.agent, experiment.risk, experiment.seed))


def finished_steps(workdir: str) -> int:
  """The env steps of a run folder's final report (``eval_report.json``); -1 if it has none."""
  path = os.path.join(workdir, "eval_report.json")
  if not os.path.exists(path):
    return -1
  with open(path) as f:
    return int(json.load(f)["env_steps"])


def has_checkpoint(workdir: str) -> bool:
  """Whether a run folder holds a checkpoint to resume from."""
  directory = os.path.join(workdir, "checkpoints")
  return os.path.isdir(directory) and any(n.endswith(".npz") for n in os.listdir(directory))


def discard_unresumable(workdir: str) -> bool:
  """Removes a run folder that died before its first checkpoint (nothing in it can be resumed); True if removed.

  Such a folder still holds ``config.json``, so ``launch/run.py`` would refuse to start over in it. A folder with a
  final report is never removed, checkpoint or not: it holds a finished run's results (asked for more frames than
  it has and without a checkpoint to extend from, it stays, and ``launch/run.py`` refuses to start over in it).
  """
  if os.path.exists(workdir) and not has_checkpoint(workdir) and finished_steps(workdir) < 0:
    shutil.rmtree(workdir)
    return True
  return False


def workdir_state(workdir: str, num_steps: int) -> str:
  """"finished" (its report reached ``num_steps``), "interrupted" (has checkpoints, not finished), "short" (finished
  with fewer frames and no checkpoint to extend from: it can be neither resumed nor started over) or "new"."""
  done = finished_steps(workdir)
  if done >= num_steps:
    return "finished"
  if has_checkpoint(workdir):
    return "interrupted"
  return "short" if done >= 0 else "new"


def trial_state(trial: Trial) -> str:
  """:func:`workdir_state` of the trial's run folder at its ``num_steps``."""
  return workdir_state(trial.workdir, trial.experiment.num_steps)


def run_trial(trial: Trial, pin: bool = False) -> dict:
  """Trains one trial to its ``num_steps`` (resuming if it has checkpoints); returns its final report. ``pin``: on a
  core of its own while one is free (``cores.claimed_core``; two pinned runs made 1.18x the frames/s of two free
  ones), for trials that run side by side."""
  for key, value in SINGLE_THREAD_ENV.items():  # read when XLA's backend starts, which happens below
    os.environ.setdefault(key, value)
  if not pin:
    return _run_trial(trial)
  from sdpg_control.experiments import cores
  with cores.claimed_core():
    return _run_trial(trial)


def _run_trial(trial: Trial) -> dict:
  from sdpg_control.experiments.run_experiment import Experiment
  state = trial_state(trial)
  if state == "finished":
    return {"status": "skipped", "env_steps": finished_steps(trial.workdir)}
  if state == "short":
    raise ValueError(f"{trial.workdir!r} finished at {finished_steps(trial.workdir)} frames and has no checkpoint to "
                     f"extend to {trial.experiment.num_steps}; move it away to train the trial again")
  if state == "new":
    discard_unresumable(trial.workdir)
  experiment = Experiment(trial.experiment, trial.builder_factory(), trial.workdir, progress=False)
  if state == "interrupted":
    experiment.restore()
  experiment.write_config()
  start = time.monotonic()
  report = experiment.run()
  return {"status": "resumed" if state == "interrupted" else "trained", "env_steps": report["env_steps"],
          "seconds": time.monotonic() - start, "return_mean": report["stats"]["mean"]["value"]}


def run_sweep(trials: Sequence[Trial], address: Optional[str] = None, num_cpus: Optional[int] = None,
              log: Callable[[str], None] = print) -> dict:
  """Runs every unfinished trial as a Ray task with one CPU; returns {trial name: result} (status, error, ...)."""
  import ray
  results = {}
  todo = []
  for trial in trials:
    if trial_state(trial) == "finished":
      results[trial.name] = {"status": "skipped", "env_steps": finished_steps(trial.workdir)}
      log(f"skip {trial.name} (finished)")
    else:
      todo.append(trial)
  if not todo:
    return results
  if not ray.is_initialized():
    kwargs = {"address": address} if address else {"num_cpus": num_cpus}
    local_ray.init(**kwargs)
  remote = ray.remote(num_cpus=1, max_retries=0)(run_trial)
  # Trials side by side each take a core of their own (a lone one keeps XLA's pool over every core).
  pin = len(todo) >= 2 and ray.cluster_resources().get("CPU", 1) >= 2
  pending = {}
  for trial in todo:
    log(f"start {trial.name} ({trial_state(trial)})")
    pending[remote.remote(trial, pin)] = trial
  while pending:
    ready, _ = ray.wait(list(pending), num_returns=1)
    trial = pending.pop(ready[0])
    try:
      results[trial.name] = ray.get(ready[0])
      log(f"done {trial.name}: {results[trial.name]}")
    except Exception as e:  # a failed trial is reported; the others go on
      message = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
      results[trial.name] = {"status": "failed", "error": message}
      log(f"FAILED {trial.name}: {message}")
  return results


METRICS = (("return_mean", "mean"), ("return_cvar_0.1", "cvar_0.1"))


def summarise(trials: Sequence[Trial], out_dir: str) -> list[dict]:
  """Writes summary.csv, summary.md and learning_curves.png for the finished trials; returns the summary rows."""
  groups: dict = {}
  for trial in trials:
    if finished_steps(trial.workdir) < 0:
      continue
    e = trial.experiment
    groups.setdefault((e.task, e.agent, e.risk), []).append(trial)
  rows = []
  for (task, agent, risk_spec), members in groups.items():
    row = {"task": task, "agent": agent, "risk": risk_spec, "seeds": len(members),
           "env_steps": min(finished_steps(t.workdir) for t in members)}
    for name, key in METRICS:
      values = []
      for t in members:
        with open(os.path.join(t.workdir, "eval_report.json")) as f:
          values.append(json.load(f)["stats"][key]["value"])
      values = np.array(values, np.float64)
      row[f"{name}_mean"] = float(values.mean())
      row[f"{name}_std"] = float(values.std(ddof=1)) if len(values) > 1 else 0.0
    rows.append(row)
  if not rows:
    return rows
  os.makedirs(out_dir, exist_ok=True)
  write_csv(os.path.join(out_dir, "summary.csv"), rows)
  lines = ["| task | agent | risk | seeds | env steps | final eval return | CVaR-0.1 |", "|---|---|---|---|---|---|---|"]
  for r in rows:
    lines.append(f"| {r['task']} | {r['agent']} | {r['risk']} | {r['seeds']} | {r['env_steps']} | "
                 f"{r['return_mean_mean']:.1f} ± {r['return_mean_std']:.1f} | "
                 f"{r['return_cvar_0.1_mean']:.1f} ± {r['return_cvar_0.1_std']:.1f} |")
  atomic_write(os.path.join(out_dir, "summary.md"), "\n".join(lines) + "\n")
  plot_curves(groups, os.path.join(out_dir, "learning_curves.png"))
  return rows


def read_curve(workdir: str) -> tuple[np.ndarray, np.ndarray]:
  """(env steps [K], evaluation mean return [K]) from a run's eval.csv."""
  with open(os.path.join(workdir, "eval.csv"), newline="") as f:
    rows = list(csv.DictReader(f))
  return (np.array([float(r["env_steps"]) for r in rows]), np.array([float(r["return_mean"]) for r in rows]))


def plot_curves(groups: dict, out_png: str) -> None:
  """One panel per task; a line per agent x risk: the mean over seeds, with a band of +- one std (ddof 1, as in
  summary.md)."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  tasks = sorted({task for task, _, _ in groups})
  fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 3.6), squeeze=False)
  for i, task in enumerate(tasks):
    ax = axes[0, i]
    for k, ((t, agent, risk_spec), members) in enumerate(sorted(groups.items())):
      if t != task:
        continue
      curves = [read_curve(m.workdir) for m in members]
      n = min(len(c[0]) for c in curves)
      steps = curves[0][0][:n]
      values = np.stack([c[1][:n] for c in curves])
      mean, std = values.mean(0), (values.std(0, ddof=1) if len(values) > 1 else np.zeros_like(values[0]))
      ax.plot(steps, mean, color=f"C{k}", label=f"{agent} {risk_spec} ({len(members)} seeds)")
      ax.fill_between(steps, mean - std, mean + std, color=f"C{k}", alpha=0.2)
    label_return_panel(ax, task)
  save_figure(fig, out_png)


def label_return_panel(ax, title: str) -> None:
  """Title, axis labels and legend of an evaluation-return-against-env-steps panel."""
  ax.set_title(title)
  ax.set_xlabel("frames (raw simulator steps)")
  ax.set_ylabel("evaluation return")
  ax.legend(fontsize=8)


def save_figure(fig, out_png: str) -> None:
  """Lays out, writes (atomically) and closes a matplotlib figure."""
  import matplotlib.pyplot as plt
  fig.tight_layout()
  tmp = out_png + ".tmp.png"
  fig.savefig(tmp, dpi=100)
  plt.close(fig)
  os.replace(tmp, out_png)


def write_csv(path: str, rows: list[dict]) -> None:
  """Writes ``rows`` (dicts with the same keys) as a CSV file, atomically."""
  import io
  buffer = io.StringIO()
  writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
  writer.writeheader()
  writer.writerows(rows)
  atomic_write(path, buffer.getvalue())


def atomic_write(path: str, text: str) -> None:
  """Writes ``text`` to ``path`` through a temporary file beside it and a rename, so a reader never sees half a file
  and a crash leaves the previous version."""
  tmp = path + ".tmp"
  with open(tmp, "w") as f:
    f.write(text)
  os.replace(tmp, path)


def write_result(out: str, payload, markdown: str, indent: int = 2) -> str:
  """A benchmark's result: ``payload`` as JSON at ``out`` and ``markdown`` at ``out`` with the extension ``.md``
  (``results/x.json`` -> ``results/x.md``), each written atomically, out's folder made if missing. Returns the
  Markdown file's path."""
  os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
  md = os.path.splitext(out)[0] + ".md"
  atomic_write(out, json.dumps(payload, indent=indent))
  atomic_write(md, markdown)
  return md
