"""The learning benchmark's results: SDPG and D4PG evaluation curves beside the published D4PG curves.

  python launch/sweep.py --sweep_dir=runs/learning --grid=benchmarks/learning_grid.yaml       # trains (resumable)
  python benchmarks/learning.py --sweep_dir=runs/learning --out_dir=benchmarks/results/learning

Steps are frames (raw simulator steps). Reads every run folder ``<sweep_dir>/<task>/<agent>_<risk>_seed<k>/`` of
the sweep (finished or not), of the ``--extra_sweeps`` (the paper preset's sweep, the peer's runs), and the
published D4PG scores (``../shared/reference/dmc_proprio-d4pg.json.gz``: DreamerV3's release, 10 seeds per task), and
writes to ``--out_dir``:

- ``evaluations.csv``: every evaluation point of every run (task, agent, risk, seed, env_steps, learner_steps,
  return_mean, return_std, return_cvar_0.1);
- ``budgets.csv`` / ``budgets.md``: at each budget (100k, 250k, 500k frames) the mean +- std over seeds of each
  agent's evaluation return at that step and of its mean evaluation return up to it (the area under the curve, for
  sample efficiency), with the number of seeds that reached it, and the published D4PG's and SAC's return there;
- ``learning_curves.png``: a panel per task, four to a row, the tasks with the most runs first; mean +- std over
  seeds per agent, the published D4PG curve dashed and the published SAC (SimBa release) dotted;
- ``runs/<task>/<run>/``: each run's raw outputs (config.json, eval.csv, train.csv, learner.csv and, once finished,
  eval_report.json; evaluation_report.json where ``launch/evaluate.py --workdir=<run>`` was run), without its
  checkpoints.

The published curves are logged at irregular steps per seed; a seed's value at step x is the linear interpolation
between its two logged points around x (a seed whose log starts after x, or ends more than 10k steps before it, does
not count at x).
"""
import csv
import gzip
import json
import os
import platform
import re
import shutil
import time

import numpy as np
from absl import app, flags

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Copied per run (source in the run folder -> name in the results): its outputs and, where launch/evaluate.py was
# run on it (default --out), the evaluation report.
# meta.json: a peer run's (benchmarks/peer_learning.py) training seconds and versions
RAW_FILES = {name: name for name in ("config.json", "eval.csv", "train.csv", "learner.csv", "eval_report.json",
                                     "meta.json")}
RAW_FILES["evaluation/report.json"] = "evaluation_report.json"
RUN_NAME = re.compile(r"^(?P<agent>[a-z0-9_]+)_(?P<risk>[^_]+)_seed(?P<seed>\d+)$")  # the inverse of sweep.run_name

FLAGS = flags.FLAGS
flags.DEFINE_string("sweep_dir", "runs/learning", "The sweep's folder (<task>/<agent>_<risk>_seed<k>/eval.csv).")
flags.DEFINE_string("out_dir", "benchmarks/results/learning", "Where the results go.")
flags.DEFINE_string("reference", os.path.join(os.path.dirname(ROOT), "shared", "reference",
                                              "dmc_proprio-d4pg.json.gz"), "Published D4PG scores (JSON, gzip).")
flags.DEFINE_bool("archive", True, "Also read the runs archived in <out_dir>/runs (raw copies of earlier sessions' "
                  "runs, committed) where the sweeps lack them.")
flags.DEFINE_bool("include_unfinished", False, "Also show runs still training (no eval_report.json, last evaluation "
                  "before their num_steps); by default they are left out and listed in meta.json.")
flags.DEFINE_list("budgets", ["100000", "250000", "500000"], "Frame budgets of the table.")
flags.DEFINE_list("extra_sweeps", [], "More sweeps as label:folder (or folder): their agents appear as "
                  "<label>_<agent>, e.g. paper:runs/learning_paper, or the peer's runs/peer.")
flags.DEFINE_string("sac_reference", os.path.join(os.path.dirname(ROOT), "shared", "reference",
                                                  "sac_simba_release.csv"),
                    "Published SAC scores (SimBa release CSV: task, seed, frames, return); empty to leave out.")


def copy_run_files(run_dir: str, target: str) -> None:
  """Copies a run folder's RAW_FILES (those it has) into ``target`` (created), under their archive names."""
  os.makedirs(target, exist_ok=True)
  for name, copy in RAW_FILES.items():
    source = os.path.join(run_dir, name)
    if os.path.exists(source):
      shutil.copyfile(source, os.path.join(target, copy))


def parse_sweeps(main_dir: str, extra: list[str]) -> list[tuple[str, str]]:
  """[(label, folder)]: the main sweep unlabelled, then each ``label:folder`` (or ``folder``) of ``extra``."""
  out = [("", main_dir)]
  for item in extra:
    label, sep, folder = item.partition(":")
    out.append((label, folder) if sep else ("", label))
  return out


def unfinished(run_dir: str, last_step: int) -> bool:
  """Whether a run is still training: no final report yet and its last evaluation before its config's ``num_steps``
  (a folder without that field, such as an archived copy rebuilt from an eval.csv, counts as finished). A peer's
  folder (``benchmarks/peer_learning.py``: no config.json) is still training until its ``meta.json``, written last,
  says ``num_steps`` and its last evaluation reached them."""
  if os.path.exists(os.path.join(run_dir, "eval_report.json")):
    return False
  if not os.path.exists(os.path.join(run_dir, "config.json")):
    try:
      with open(os.path.join(run_dir, "meta.json")) as f:
        num_steps = json.load(f).get("num_steps")
    except (OSError, ValueError):
      return True
    return num_steps is not None and last_step < int(num_steps)
  try:
    with open(os.path.join(run_dir, "config.json")) as f:
      num_steps = json.load(f).get("experiment", {}).get("num_steps")
  except (OSError, ValueError):
    return False
  return num_steps is not None and last_step < int(num_steps)


def read_runs(sweep_dir: str, label: str = "", skipped: list | None = None) -> list[dict]:
  """Every evaluation point of every run folder under ``sweep_dir``, as rows sorted by task, agent, risk, seed, step.

  Steps are frames. With a ``label``, each agent is named ``<label>_<agent>``; ``run_dir`` is the run's folder. Runs
  still training (:func:`unfinished`) are left out unless ``skipped`` is None; their folders are appended to it."""
  rows = []
  for task in sorted(os.listdir(sweep_dir)):
    task_dir = os.path.join(sweep_dir, task)
    if not os.path.isdir(task_dir):
      continue
    for run in sorted(os.listdir(task_dir)):
      match = RUN_NAME.match(run)
      path = os.path.join(task_dir, run, "eval.csv")
      if not match or not os.path.exists(path):
        continue
      agent = f"{label}_{match['agent']}" if label else match["agent"]
      with open(path, newline="") as f:
        points = list(csv.DictReader(f))
      if skipped is not None and points and unfinished(os.path.join(task_dir, run), int(points[-1]["env_steps"])):
        skipped.append(os.path.join(task_dir, run))
        continue
      for r in points:
        rows.append({"task": task, "agent": agent, "risk": match["risk"], "seed": int(match["seed"]),
                     "env_steps": int(r["env_steps"]), "learner_steps": int(r["learner_steps"]),
                     "return_mean": float(r["return_mean"]), "return_std": float(r["return_std"]),
                     "return_cvar_0.1": float(r["return_cvar_0.1"]), "run_dir": os.path.join(task_dir, run)})
  rows.sort(key=lambda r: (r["task"], r["agent"], r["risk"], r["seed"], r["env_steps"]))
  return rows


def load_reference(path: str) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
  """{task: [(steps [K_s], returns [K_s]) per seed]} from a DreamerV3-style score file (task names without 'dmc_')."""
  with gzip.open(path, "rt") as f:
    entries = json.load(f)
  curves: dict = {}
  for e in entries:
    task = e["task"][len("dmc_"):] if e["task"].startswith("dmc_") else e["task"]
    order = np.argsort(np.asarray(e["xs"], np.float64), kind="stable")
    curves.setdefault(task, []).append((np.asarray(e["xs"], np.float64)[order],
                                        np.asarray(e["ys"], np.float64)[order]))
  return curves


def load_sac_reference(path: str) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
  """{task: [(frames [K_s], returns [K_s]) per seed]} from the SimBa release's SAC CSV (task, seed, frames, return)."""
  if not path or not os.path.exists(path):
    return {}
  by_seed: dict = {}
  with open(path, newline="") as f:
    for r in csv.DictReader(f):
      by_seed.setdefault((r["task"], r["seed"]), []).append((float(r["frames"]), float(r["return"])))
  curves: dict = {}
  for (task, _), points in sorted(by_seed.items()):
    points.sort()
    curves.setdefault(task, []).append((np.array([p[0] for p in points]), np.array([p[1] for p in points])))
  return curves


END_TOLERANCE = 10_000  # published logs end anywhere from 490k to 500k: a log ending this close to a step counts


def reference_at(seeds: list[tuple[np.ndarray, np.ndarray]], step: float) -> np.ndarray:
  """Each seed's return at ``step`` (linear interpolation; a log ending less than END_TOLERANCE steps before it gives
  its last value), for the seeds whose log covers it: shape [S']."""
  values = [np.interp(step, xs, ys) for xs, ys in seeds if xs[0] <= step <= xs[-1] + END_TOLERANCE]
  return np.asarray(values, np.float64)


def mean_std(values: np.ndarray) -> tuple[float, float]:
  """Mean and sample standard deviation (ddof 1; 0 for a single value; both NaN for none) of ``values`` [S]."""
  values = np.asarray(values, np.float64)
  if len(values) == 0:
    return float("nan"), float("nan")
  return float(values.mean()), (float(values.std(ddof=1)) if len(values) > 1 else 0.0)


def runs_at(rows: list[dict], task: str, agent: str, risk: str, step: int) -> np.ndarray:
  """The evaluation return at exactly ``step`` of every seed of (task, agent, risk) that reached it: shape [S']."""
  return np.asarray([r["return_mean"] for r in rows if (r["task"], r["agent"], r["risk"], r["env_steps"])
                     == (task, agent, risk, step)], np.float64)


def runs_auc(rows: list[dict], task: str, agent: str, risk: str, step: int) -> np.ndarray:
  """Per seed that reached ``step``: the mean evaluation return over its evaluations at 0 < env steps <= ``step``
  (the area under its learning curve per step, a measure of sample efficiency): shape [S']."""
  values = []
  for seed in sorted({r["seed"] for r in rows if (r["task"], r["agent"], r["risk"]) == (task, agent, risk)}):
    curve = [r for r in rows if (r["task"], r["agent"], r["risk"], r["seed"]) == (task, agent, risk, seed)]
    if any(r["env_steps"] == step for r in curve):
      values.append(np.mean([r["return_mean"] for r in curve if 0 < r["env_steps"] <= step]))
  return np.asarray(values, np.float64)


def budget_table(rows: list[dict], reference: dict, budgets: list[int], sac: dict = None) -> list[dict]:
  """One row per task x budget: each agent's mean, std and seeds at that step and of its area under the curve up to
  it (:func:`runs_auc`), and the published D4PG's (and SAC's, where given) return at that step."""
  groups = sorted({(r["agent"], r["risk"]) for r in rows})
  table = []
  for task in sorted({r["task"] for r in rows}):
    for budget in budgets:
      row: dict = {"task": task, "env_steps": budget}
      for agent, risk in groups:
        name = agent if risk == "neutral" else f"{agent}_{risk}"
        for column, values in ((name, runs_at(rows, task, agent, risk, budget)),
                               (f"{name}_auc", runs_auc(rows, task, agent, risk, budget))):
          row.update(_cell(column, values))
      row.update(_cell("published_d4pg", reference_at(reference.get(task, []), budget)))
      if sac is not None:
        row.update(_cell("published_sac", reference_at(sac.get(task, []), budget)))
      table.append(row)
  return table


def _cell(column: str, values: np.ndarray) -> dict:
  mean, std = mean_std(values)
  return {f"{column}_mean": mean, f"{column}_std": std, f"{column}_seeds": len(values)}


def markdown(table: list[dict]) -> str:
  """The budget table in Markdown; a cell no seed reached is '-'."""
  names = [k[:-len("_mean")] for k in table[0] if k.endswith("_mean")]
  lines = ["| task | env steps | " + " | ".join(n.replace("_", " ") for n in names) + " |",
           "|---|---|" + "---|" * len(names)]
  for row in table:
    cells = []
    for n in names:
      seeds = row[f"{n}_seeds"]
      cells.append("-" if seeds == 0 else f"{row[f'{n}_mean']:.1f} ± {row[f'{n}_std']:.1f} ({seeds})")
    lines.append(f"| {row['task']} | {row['env_steps'] // 1000}k | " + " | ".join(cells) + " |")
  return "\n".join(lines) + ("\n\n(mean ± std over seeds, number of seeds in brackets; 'auc': the mean evaluation "
                             "return over a run's evaluations from 10k steps up to the budget)\n")


def seed_count_label(steps: list, counts: list) -> str:
  """How many seeds a curve averages, and where that number falls: "3 seeds", or "3 seeds, 2 after 100k" when
  some runs are longer than others (counts[i] seeds at steps[i]; steps ascending)."""
  label = f"{max(counts)} seed" + ("s" if max(counts) != 1 else "")
  last = counts[-1]
  if last < max(counts):
    cut = max(s for s, c in zip(steps, counts) if c > last)
    label += f", {last} after {cut / 1000:g}k"
  return label


def curve_colors(rows: list[dict]) -> dict:
  """{(agent, risk): matplotlib colour}, one colour per curve across every panel (the sorted curves of all tasks
  take C0, C1, ...), so an agent keeps its colour on a task where another agent has no run."""
  return {group: f"C{k}" for k, group in enumerate(sorted({(r["agent"], r["risk"]) for r in rows}))}


PANELS_PER_ROW = 4


def panel_order(rows: list[dict]) -> list[str]:
  """The figure's tasks, those with the most runs first (the benchmark's tasks, several seeds per agent, before the
  single-seed tasks outside it), then by name."""
  runs = {}
  for r in rows:
    runs.setdefault(r["task"], set()).add((r["agent"], r["risk"], r["seed"]))
  return sorted(runs, key=lambda task: (-len(runs[task]), task))


def plot(rows: list[dict], reference: dict, out_png: str, sac: dict = None) -> None:
  """A panel per task: each agent's mean +- std over seeds, and the published D4PG curve (dashed) and SAC curve
  (dotted, where given) up to the runs' furthest step."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  from sdpg_control.experiments import sweep
  tasks = panel_order(rows)
  colors = curve_colors(rows)
  ncols = min(PANELS_PER_ROW, len(tasks))
  nrows = -(-len(tasks) // ncols)
  fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.6 * nrows), squeeze=False)
  for ax in axes.flat[len(tasks):]:
    ax.set_visible(False)
  for i, task in enumerate(tasks):
    ax = axes[i // ncols, i % ncols]
    task_rows = [r for r in rows if r["task"] == task]
    limit = max(r["env_steps"] for r in task_rows)
    for agent, risk in sorted({(r["agent"], r["risk"]) for r in task_rows}):
      color = colors[(agent, risk)]
      steps = sorted({r["env_steps"] for r in task_rows if (r["agent"], r["risk"]) == (agent, risk)})
      per_step = [runs_at(rows, task, agent, risk, s) for s in steps]
      x = np.array(steps)
      mean, std = (np.array(c) for c in zip(*(mean_std(v) for v in per_step)))
      label = agent if risk == "neutral" else f"{agent} {risk}"
      ax.plot(x, mean, color=color, label=f"{label} ({seed_count_label(steps, [len(v) for v in per_step])})")
      ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.2)
    for published, style, name in ((reference, "k--", "D4PG"), (sac or {}, "k:", "SAC")):
      if not published.get(task):
        continue
      grid = np.linspace(0, limit, 51)
      ref = [(s, reference_at(published[task], s)) for s in grid]
      ref = [(s, *mean_std(v)) for s, v in ref if len(v) > 1]
      if ref:
        x, mean, std = (np.array(c) for c in zip(*ref))
        ax.plot(x, mean, style, label=f"published {name} ({len(published[task])} seeds)")
        ax.fill_between(x, mean - std, mean + std, color="k", alpha=0.08)
    ax.set_xlim(0, limit)
    sweep.label_return_panel(ax, task)
  sweep.save_figure(fig, out_png)


def loop_timing(rows: list[dict]) -> dict:
  """Per agent, from the runs' train.csv: milliseconds per learner update and per frame of environment + acting
  (as the runs measured them, inside the training loop)."""
  totals: dict = {}
  for agent, run_dir in sorted({(r["agent"], r["run_dir"]) for r in rows}):
    path = os.path.join(run_dir, "train.csv")
    if not os.path.exists(path):
      continue
    with open(path, newline="") as f:
      episodes = list(csv.DictReader(f))
    if not episodes:
      continue
    t = totals.setdefault(agent, {"update_s": 0.0, "updates": 0, "env_act_s": 0.0, "env_steps": 0})
    t["update_s"] += sum(float(e["update_seconds"]) for e in episodes)
    t["env_act_s"] += sum(float(e["env_seconds"]) + float(e["actor_seconds"]) for e in episodes)
    t["updates"] += int(episodes[-1]["learner_steps"])
    t["env_steps"] += int(episodes[-1]["env_steps"])
  return {agent: {"ms_per_update": 1e3 * t["update_s"] / max(t["updates"], 1),
                  "ms_per_env_step_env_and_acting": 1e3 * t["env_act_s"] / max(t["env_steps"], 1)}
          for agent, t in totals.items()}


def main(argv):
  del argv
  from sdpg_control.experiments import sweep
  if not os.path.isdir(FLAGS.sweep_dir):
    raise app.UsageError(f"--sweep_dir={FLAGS.sweep_dir} is not a folder")
  sweeps = parse_sweeps(FLAGS.sweep_dir, FLAGS.extra_sweeps)
  for _, folder in sweeps[1:]:
    if not os.path.isdir(folder):
      raise app.UsageError(f"--extra_sweeps: {folder} is not a folder")
  skipped = None if FLAGS.include_unfinished else []
  rows = [r for label, folder in sweeps for r in read_runs(folder, label, skipped)]
  archive = os.path.join(FLAGS.out_dir, "runs")
  if FLAGS.archive and os.path.isdir(archive):
    # Runs kept from earlier sessions (their raw copies, written below): the live sweeps' own runs win.
    live = {(r["task"], r["agent"], r["risk"], r["seed"]) for r in rows}
    rows += [r for r in read_runs(archive) if (r["task"], r["agent"], r["risk"], r["seed"]) not in live]
    rows.sort(key=lambda r: (r["task"], r["agent"], r["risk"], r["seed"], r["env_steps"]))
  if not rows:
    raise app.UsageError(f"no run with an eval.csv under --sweep_dir={FLAGS.sweep_dir}")
  try:
    budgets = [int(b) for b in FLAGS.budgets]
  except ValueError:
    raise app.UsageError(f"--budgets must be integers, got {FLAGS.budgets}")
  reference = load_reference(FLAGS.reference)
  sac = load_sac_reference(FLAGS.sac_reference) if FLAGS.sac_reference else None
  os.makedirs(FLAGS.out_dir, exist_ok=True)
  sweep.write_csv(os.path.join(FLAGS.out_dir, "evaluations.csv"), [
      {k: v for k, v in r.items() if k != "run_dir"} for r in rows])
  table = budget_table(rows, reference, budgets, sac)
  sweep.write_csv(os.path.join(FLAGS.out_dir, "budgets.csv"), table)
  sweep.atomic_write(os.path.join(FLAGS.out_dir, "budgets.md"), markdown(table))
  plot(rows, reference, os.path.join(FLAGS.out_dir, "learning_curves.png"), sac)
  for task, agent, risk_spec, seed, run_dir in sorted({(r["task"], r["agent"], r["risk"], r["seed"], r["run_dir"])
                                                       for r in rows}):
    target = os.path.join(FLAGS.out_dir, "runs", task, sweep.run_name(agent, risk_spec, seed))
    if os.path.abspath(run_dir) == os.path.abspath(target):
      continue                                                   # an archived run: already here
    copy_run_files(run_dir, target)
  import jax
  timing = loop_timing(rows)
  command = " ".join(["python benchmarks/learning.py", f"--sweep_dir={FLAGS.sweep_dir}"]
                     + ([f"--extra_sweeps={','.join(FLAGS.extra_sweeps)}"] if FLAGS.extra_sweeps else []))
  meta = {"command": command, "date": time.strftime("%Y-%m-%d"),
          "machine": f"{platform.machine()}, {os.cpu_count()} CPUs", "python": platform.python_version(),
          "jax": jax.__version__, "reference": os.path.basename(FLAGS.reference),
          "runs": len({(r["task"], r["agent"], r["risk"], r["seed"]) for r in rows}),
          "unfinished_left_out": sorted(skipped or []), "loop_timing": timing}
  sweep.atomic_write(os.path.join(FLAGS.out_dir, "meta.json"), json.dumps(meta, indent=2) + "\n")
  print(markdown(table))


if __name__ == "__main__":
  app.run(main)
