"""The recipe's ablation table: one default changed per row, both agents, the learning benchmark's protocol.

  .venv/bin/python benchmarks/ablations.py --grid=benchmarks/ablation_grid.yaml --run   # trains the rows (resumable)
  .venv/bin/python benchmarks/ablations.py --grid=benchmarks/ablation_grid.yaml         # writes the table only

Each row is a ``launch/sweep.py`` sweep in ``<runs_dir>/<row>/`` (the same tasks, seeds, budget and evaluation as
``benchmarks/learning_grid.yaml``, with the row's changes); the "recipe" row reads the learning benchmark's sweep.
The table (``<table_dir>/ablations.csv`` and ``.md``): per row, task and agent, the mean +- std over seeds of the
evaluation return at the budget and of the area under the curve up to it, with the change against the row's baseline:
the recipe, or the row the grid names as its ``baseline`` (rows measured against an earlier recipe, e.g. one whose
action repeat was 2, keep that recipe's runs as a row and compare with it).
Every row's run files are copied to ``<table_dir>/runs/<row>/`` (committed) and read back where ``<runs_dir>`` no
longer has the run, as the learning benchmark does with its archive.
"""
import os
import subprocess
import sys

import numpy as np
import yaml
from absl import app, flags

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import learning  # noqa: E402  (the learning benchmark's readers)

FLAGS = flags.FLAGS
flags.DEFINE_string("grid", "benchmarks/ablation_grid.yaml", "The ablation grid (YAML).")
flags.DEFINE_string("runs_dir", "runs/ablations", "Where the rows' sweeps go.")
flags.DEFINE_string("recipe_dir", "benchmarks/results/learning/runs",
                    "The recipe row's runs: the learning benchmark's archive (benchmarks/learning.py keeps it "
                    "up to date), or its live sweep, runs/learning.")
flags.DEFINE_string("table_dir", "benchmarks/results/ablations", "Where the table goes.")
flags.DEFINE_bool("run", False, "Train the rows first (each a resumable sweep), in the grid's order.")
flags.DEFINE_list("rows", None, "Only these rows (default: all).")
flags.DEFINE_list("agents", None, "With --run, train only these agents' runs of each row (default: the row's "
                  "agents); the table always shows every agent.")
flags.DEFINE_integer("num_cpus", None, "CPUs of the local Ray for each row's sweep (default: all).")


def row_agents(grid: dict, row: dict) -> list[str]:
  """The agents row ``row`` trains (and the table shows): its own ``agents``, or the grid's."""
  return row.get("agents", grid["agents"])


def row_dir(name: str, row: dict) -> str:
  """Where row ``name``'s sweep lives: ``<runs_dir>/<row>``, or the row's own ``sweep_dir`` (a sweep it shares, as
  the paper preset's row shares the learning benchmark's paper sweep, runs/learning_paper)."""
  return row.get("sweep_dir") or os.path.join(FLAGS.runs_dir, name)


def sweep_command(grid: dict, name: str, row: dict) -> list[str]:
  """The launch/sweep.py command line that trains row ``name``."""
  command = [sys.executable, os.path.join(ROOT, "launch", "sweep.py"),
             f"--sweep_dir={row_dir(name, row)}", f"--tasks={','.join(grid['tasks'])}", f"--agents={','.join(row_agents(grid, row))}",
             f"--seeds={','.join(str(s) for s in grid['seeds'])}", f"--num_steps={grid['num_steps']}",
             "--eval_every=10000", "--eval_episodes=10", "--checkpoint_every=10000"]
  for key in ("preset", "action_repeat", "updates_per_frame", "update_period"):
    if key in row:
      command.append(f"--{key}={row[key]}")
  if FLAGS.num_cpus:
    command.append(f"--num_cpus={FLAGS.num_cpus}")
  return command


def row_config_flag(row: dict, agent: str):
  config = row.get("config", "")
  return config.get(agent, "") if isinstance(config, dict) else config


def row_runs(name: str, row: dict) -> list[dict]:
  """Row ``name``'s evaluation rows: its live sweep's finished runs, and the archived copies of runs the sweep lacks
  finished. A live run still training (``learning.unfinished``) is left out, so it is neither in the table nor
  archived (over a finished copy, if the archive has one: that copy is read instead)."""
  live_dir, archive_dir = row_dir(name, row), os.path.join(FLAGS.table_dir, "runs", name)
  runs = learning.read_runs(live_dir, skipped=[]) if os.path.isdir(live_dir) else []
  key = lambda r: (r["task"], r["agent"], r["risk"], r["seed"])
  live = {key(r) for r in runs}
  if os.path.isdir(archive_dir):
    runs += [r for r in learning.read_runs(archive_dir) if key(r) not in live]
  return runs


def archive(name: str, runs: list[dict]) -> None:
  """Copy row ``name``'s live run files (``learning.RAW_FILES``) to ``<table_dir>/runs/<name>/<task>/<run>/``."""
  for task, run_dir in sorted({(r["task"], r["run_dir"]) for r in runs}):
    target = os.path.join(FLAGS.table_dir, "runs", name, task, os.path.basename(run_dir))
    if os.path.abspath(run_dir) == os.path.abspath(target):
      continue                                                   # already the archived copy
    learning.copy_run_files(run_dir, target)


def check_baselines(grid: dict) -> None:
  """Every row's ``baseline`` is "recipe" or another row of the grid that has no baseline of its own."""
  for name, row in grid["rows"].items():
    base = row.get("baseline", "recipe")
    if base != "recipe" and (base not in grid["rows"] or "baseline" in grid["rows"][base] or base == name):
      raise app.UsageError(f"row {name}: baseline {base!r} must be 'recipe' or another row without a baseline of "
                           f"its own; the grid's rows are {', '.join(grid['rows'])}")


def table(grid: dict, names: list[str]) -> list[dict]:
  budget = int(grid["num_steps"])
  recipe = learning.read_runs(FLAGS.recipe_dir) if os.path.isdir(FLAGS.recipe_dir) else []
  recipe = [r for r in recipe if r["seed"] in grid["seeds"] and r["task"] in grid["tasks"]]
  cache = {"recipe": recipe}

  def runs_of(name: str) -> list[dict]:
    if name not in cache:
      cache[name] = row_runs(name, grid["rows"][name])
      archive(name, cache[name])
    return cache[name]

  rows = []
  for name in ["recipe"] + names:
    runs = runs_of(name)
    base_name = "recipe" if name == "recipe" else grid["rows"][name].get("baseline", "recipe")
    base_runs = runs_of(base_name)
    agents = grid["agents"] if name == "recipe" else row_agents(grid, grid["rows"][name])
    for task in grid["tasks"]:
      for agent in agents:   # a row lists only the agents it trains (an SDPG-only row has no D4PG lines)
        at = learning.runs_at(runs, task, agent, "neutral", budget)
        auc = learning.runs_auc(runs, task, agent, "neutral", budget)
        base = learning.runs_at(base_runs, task, agent, "neutral", budget)
        mean, std = learning.mean_std(at)
        auc_mean, auc_std = learning.mean_std(auc)
        rows.append({"row": name, "task": task, "agent": agent, "seeds": len(at), "return_mean": mean,
                     "return_std": std, "auc_mean": auc_mean, "auc_std": auc_std, "baseline": base_name,
                     "change_vs_baseline": mean - learning.mean_std(base)[0] if len(at) and len(base)
                     else float("nan")})
  return rows


def markdown(rows: list[dict], budget: int) -> str:
  lines = [f"| row | task | agent | seeds | return at {budget // 1000}k | auc | change | against |",
           "|---|---|---|---|---|---|---|---|"]
  for r in rows:
    if r["seeds"] == 0:
      lines.append(f"| {r['row']} | {r['task']} | {r['agent']} | 0 | - | - | - | {r['baseline']} |")
      continue
    change = "" if np.isnan(r["change_vs_baseline"]) else f"{r['change_vs_baseline']:+.1f}"
    lines.append(f"| {r['row']} | {r['task']} | {r['agent']} | {r['seeds']} | {r['return_mean']:.1f} ± "
                 f"{r['return_std']:.1f} | {r['auc_mean']:.1f} ± {r['auc_std']:.1f} | {change} | {r['baseline']} |")
  return "\n".join(lines) + "\n"


def main(argv):
  del argv
  with open(FLAGS.grid) as f:
    grid = yaml.safe_load(f)
  names = [n for n in grid["rows"] if FLAGS.rows is None or n in FLAGS.rows]
  unknown = sorted(set(FLAGS.rows or []) - set(grid["rows"]))
  if unknown:
    raise app.UsageError(f"--rows: unknown rows {unknown}; the grid has {', '.join(grid['rows'])}")
  check_baselines(grid)
  unknown = sorted(set(FLAGS.agents or []) - set(grid["agents"]))
  if unknown:
    raise app.UsageError(f"--agents: unknown agents {unknown}; the grid has {', '.join(grid['agents'])}")
  if FLAGS.run:
    for name in names:
      row = grid["rows"][name]
      for agent in row_agents(grid, row):
        if FLAGS.agents is not None and agent not in FLAGS.agents:
          continue
        command = sweep_command(grid, name, {**row, "agents": [agent]}) + [f"--config={row_config_flag(row, agent)}"]
        print(" ".join(command), flush=True)
        subprocess.run(command, check=True)
  from sdpg_control.experiments import sweep
  os.makedirs(FLAGS.table_dir, exist_ok=True)
  rows = table(grid, names)
  sweep.write_csv(os.path.join(FLAGS.table_dir, "ablations.csv"), rows)
  text = markdown(rows, int(grid["num_steps"]))
  sweep.atomic_write(os.path.join(FLAGS.table_dir, "ablations.md"), text)
  print(text)


if __name__ == "__main__":
  app.run(main)
