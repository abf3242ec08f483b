"""The statistics and run-folder reading of benchmarks/risk_tradeoff.py, without its flags (importable by tests).

A risk range's run (``cvar:0.05..1``: one actor conditioned on the level; ``cvar:0.05..1~log`` draws its training
levels log-uniformly) gives one row per evaluated level, named ``<range>@<level>``; :func:`compare` pairs each
risk-averse arm with the neutral one by seed.
"""
import csv
import dataclasses
import json
import os

import numpy as np

import agents
from agents import runs
from sdpg_control.experiments import sweep

COMPARED = ["return_mean", "return_cvar_0.1", "risk_events_per_episode"]


def read_csv(path):
  with open(path, newline="") as f:
    return list(csv.DictReader(f))


def config_changes(workdir) -> str:
  """The run's agent settings that differ from its agent's recipe (``agents.PRESETS[agent]["control"]`` as the code
  stands), ``"k=v,..."`` sorted by name in ``launch/run.py --config``'s syntax; ``""`` at the recipe or without a
  ``config.json``. Two arms of one agent on one task are only paired when these agree (:func:`compare`)."""
  if not os.path.exists(os.path.join(workdir, "config.json")):
    return ""
  saved, config, _ = runs.read(workdir)
  recipe = agents.PRESETS[saved["agent"]]["control"]
  changes = []
  for name in sorted(f.name for f in dataclasses.fields(config)):
    value = getattr(config, name)
    if value != getattr(recipe, name):
      changes.append(f"{name}=" + ("(" + ",".join(map(str, value)) + ")" if isinstance(value, tuple) else str(value)))
  return ",".join(changes)


def is_range(risk_spec: str) -> bool:
  return ".." in risk_spec


def per_task(values, tasks, name: str):
  """One value for every task, or one per task -> a list as long as ``tasks``; ValueError names the mismatch."""
  values = list(values)
  if len(values) == 1:
    return values * len(tasks)
  if len(values) != len(tasks):
    raise ValueError(f"{name} has {len(values)} values for {len(tasks)} tasks; give one, or one per task")
  return values


ARM_OPTIONS = {"log": ("level_sampling", "log"), "uniform": ("level_sampling", "uniform"),
               "logfeature": ("level_feature", "log")}
"""What a ``~`` option of an arm name passes to launch/run.py."""


def split_arm(risk_spec: str):
  """An arm ``cvar:0.05..1~log~logfeature`` -> (``cvar:0.05..1``, ``{"level_sampling": "log", "level_feature":
  "log"}``): launch/run.py's --risk and the flags its ``~`` options set (:data:`ARM_OPTIONS`; an arm without one
  takes run.py's default). ValueError names an unknown option."""
  spec, *options = risk_spec.split("~")
  flags = {}
  for option in options:
    if option not in ARM_OPTIONS:
      raise ValueError(f"arm {risk_spec!r}: unknown option ~{option}; allowed: "
                       f"{', '.join('~' + o for o in ARM_OPTIONS)}")
    name, value = ARM_OPTIONS[option]
    flags[name] = value
  return spec, flags


def split_sampling(risk_spec: str):
  """An arm ``cvar:0.05..1~log`` -> (``cvar:0.05..1``, ``log``): launch/run.py's --risk and --level_sampling (an arm
  without ``~log`` / ``~uniform`` takes run.py's default, ``auto``; its run folders from before 2026-12-18 drew
  uniformly and resume so)."""
  spec, flags = split_arm(risk_spec)
  return spec, flags.get("level_sampling", "auto")


def split_level(label: str):
  """A row's risk ``cvar:0.05..1~log@0.25`` -> (``cvar:0.05..1~log``, 0.25), the conditioned arm and its level;
  a fixed arm's ``cvar0.1`` -> (``cvar0.1``, None)."""
  arm, at, level = label.rpartition("@")
  return (arm, float(level)) if at else (label, None)


def level_spec(risk_spec: str, level: str) -> str:
  """``cvar:0.05..1`` at level ``0.1`` -> ``cvar0.1`` (the fixed measure the conditioned actor then maximises)."""
  return f"{risk_spec.split(':', 1)[0]}{level}"


def paired_bootstrap(differences, num_resamples: int = 10000, level: float = 0.95, seed: int = 0):
  """(mean, low, high): the mean of per-seed differences [S] and its percentile bootstrap interval, resampling the
  S seeds with replacement ``num_resamples`` times (each resample's mean; the ``(1 - level) / 2`` and
  ``(1 + level) / 2`` quantiles). One seed gives (d, d, d): no spread to resample."""
  d = np.asarray(differences, np.float64)
  if d.ndim != 1 or len(d) == 0:
    raise ValueError(f"differences must be a non-empty 1-d sequence, got shape {d.shape}")
  rng = np.random.default_rng(seed)
  means = d[rng.integers(0, len(d), size=(num_resamples, len(d)))].mean(axis=1)
  alpha = (1.0 - level) / 2.0
  return float(d.mean()), float(np.quantile(means, alpha)), float(np.quantile(means, 1.0 - alpha))


# Below 3 seeds a percentile bootstrap of the mean is only the seeds' range (one seed: a point; two: [d1, d2]), so no
# interval is claimed to exclude 0 (it is still written).
MIN_SEEDS = 3


def arm_key(row):
  """(task, agent, config, frames, risk): what makes runs one arm, whose seeds are averaged (``summary.csv``) and
  paired with another arm's (:func:`compare`): the same settings (:func:`config_changes`; "" is the recipe) and the
  same training budget (``env_steps``; "" where a row has none)."""
  return row["task"], row["agent"], row.get("config", ""), row.get("env_steps", ""), row["risk"]


def compare(rows, baseline: str = "neutral", metrics=COMPARED, num_resamples: int = 10000):
  """Rows of comparison.csv: for each (task, agent, risk != baseline, metric), risk minus baseline over the seeds
  that both have, paired by seed (the same seed trains both in the same environment draws), each arm paired only
  with the baseline of its own settings and frames (:func:`arm_key`; the row's ``config`` and ``frames``)."""
  out = []
  first = {}
  for r in rows:
    first.setdefault(r["risk"], len(first))   # risks in the order the rows first show them (the sweep's --risks)
  keys = sorted({arm_key(r) for r in rows},
                key=lambda k: (k[0], k[1], k[2], str(k[3]), k[4] == baseline, first[k[4]]))
  for task, agent, config, frames, risk_spec in keys:
    if risk_spec == baseline:
      continue
    base = {r["seed"]: r for r in rows if arm_key(r) == (task, agent, config, frames, baseline)}
    other = {r["seed"]: r for r in rows if arm_key(r) == (task, agent, config, frames, risk_spec)}
    seeds = sorted(set(base) & set(other))
    if not seeds:
      continue
    for metric in metrics:
      diff, low, high = paired_bootstrap([other[s][metric] - base[s][metric] for s in seeds], num_resamples)
      out.append({"task": task, "agent": agent, "config": config, "frames": frames, "risk": risk_spec,
                  "metric": metric, "seeds": len(seeds),
                  "baseline_mean": float(np.mean([base[s][metric] for s in seeds])),
                  "risk_mean": float(np.mean([other[s][metric] for s in seeds])),
                  "difference": diff, "ci_low": low, "ci_high": high,
                  "excludes_zero": bool(len(seeds) >= MIN_SEEDS and (low > 0.0 or high < 0.0))})
  return out


def train_seconds(workdir) -> float:
  """The run's training time in seconds: train.csv's ``episode_seconds`` summed (acting, environment and updates of
  every training episode; evaluations and checkpoints left out); nan without a train.csv."""
  path = os.path.join(workdir, "train.csv")
  if not os.path.exists(path):
    return float("nan")
  return float(sum(float(r["episode_seconds"]) for r in read_csv(path)))


def collect(task, agent, risk_spec, seed, workdir):
  """The run's rows: one for a fixed level, one per ``--levels`` value (``<range>@<level>``) for a risk range."""
  seconds, config = train_seconds(workdir), config_changes(workdir)
  with open(os.path.join(workdir, "evaluation", "report.json")) as f:
    report = json.load(f)
  if is_range(risk_spec):
    nan = float("nan")
    rows = []
    for r in read_csv(os.path.join(workdir, "evaluation", "risk_levels.csv")):
      level = float(r["level"])
      at_cvar_01 = risk_spec.startswith("cvar") and level == 0.1   # the critic columns are CVaR-0.1's
      rows.append({"task": task, "agent": agent, "config": config, "risk": f"{risk_spec}@{level:g}", "seed": int(seed),
                   "env_steps": sweep.finished_steps(workdir), "episodes": report["num_episodes"],
                   "return_mean": float(r["return_mean"]), "return_cvar_0.1": float(r["return_cvar_0.1"]),
                   "return_min": nan, "risk_events_per_episode": float(r["risk_events_per_episode"]),
                   "episodes_with_risk_event": nan, "train_seconds": seconds,
                   "critic_predicted_cvar_0.1": float(r["predicted_risk"]) if at_cvar_01 else nan,
                   "critic_pooled_cvar_0.1": float(r.get("predicted_pooled_risk") or nan) if at_cvar_01 else nan,
                   "monte_carlo_discounted_cvar_0.1": float(r["monte_carlo_risk"]) if at_cvar_01 else nan,
                   "monte_carlo_bootstrapped_cvar_0.1":
                       float(r.get("monte_carlo_bootstrapped_risk") or nan) if at_cvar_01 else nan})
    return rows
  stats, events = report["stats"], report.get("risk_events", {})
  return [{"task": task, "agent": agent, "config": config, "risk": risk_spec, "seed": int(seed),
          "env_steps": sweep.finished_steps(workdir), "episodes": report["num_episodes"],
          "return_mean": stats["mean"]["value"], "return_cvar_0.1": stats["cvar_0.1"]["value"],
          "return_min": stats["min"]["value"],
          "risk_events_per_episode": events.get("per_episode_mean", float("nan")),
          "episodes_with_risk_event": events.get("episodes_with_any", float("nan")), "train_seconds": seconds,
          # The critic's view at the initial states, against the Monte-Carlo discounted returns from them: summed up
          # to the time limit, and with the critic's value of the rest added (nan in reports from before 2026-12-18).
          "critic_predicted_cvar_0.1": report["critic"]["predicted_cvar0.1"],
          # the measure of the pooled prediction: what the Monte-Carlo CVaR-0.1 of returns from those states estimates
          "critic_pooled_cvar_0.1": report["critic"].get("predicted_pooled_cvar0.1", float("nan")),
          "monte_carlo_discounted_cvar_0.1": report["critic"]["monte_carlo_cvar0.1"],
          "monte_carlo_bootstrapped_cvar_0.1": report["critic"].get("monte_carlo_bootstrapped_cvar0.1",
                                                                    float("nan"))}]


def late_rows(task, agent, risk_spec, seed, workdir, start_fraction: float):
  """The run's late-training row, from its training-time evaluations (``eval.csv``: ``--eval_episodes`` episodes,
  10 in these sweeps, every ``--eval_every`` frames): the mean over the evaluations at or after ``start_fraction`` of
  the run's last evaluated frame of ``return_mean``, ``return_cvar_0.1`` (each evaluation's CVaR-0.1 of its episodes:
  with 10 episodes, its worst one) and ``risk_events_per_episode``. A policy that wanders between holds is scored on
  where it spends the late part of training, not on where its last snapshot stands. [] for a risk range's run (its
  training evaluations hold the range's top level only) or a run without evaluations; ValueError for a
  ``start_fraction`` outside [0, 1]."""
  if not 0.0 <= start_fraction <= 1.0:
    raise ValueError(f"the late window's start {start_fraction!r} must lie in [0, 1] (a fraction of the frames)")
  path = os.path.join(workdir, "eval.csv")
  if is_range(risk_spec) or not os.path.exists(path):
    return []
  evaluations = read_csv(path)
  if not evaluations:
    return []
  last = max(int(r["env_steps"]) for r in evaluations)
  late = [r for r in evaluations if int(r["env_steps"]) >= start_fraction * last]   # never empty: ``last`` is in
  # a task without risky events has no risk_events_mean column: nan, as collect() gives
  mean = lambda key: float(np.mean([float(r.get(key) or "nan") for r in late]))
  return [{"task": task, "agent": agent, "config": config_changes(workdir), "risk": risk_spec, "seed": int(seed),
           "env_steps": sweep.finished_steps(workdir), "from_frames": min(int(r["env_steps"]) for r in late),
           "to_frames": last, "evaluations": len(late),
           "return_mean": mean("return_mean"), "return_cvar_0.1": mean("return_cvar_0.1"),
           "risk_events_per_episode": mean("risk_events_mean")}]


def agent_label(row) -> str:
  """The agent as the tables show it: ``sdpg``, or ``sdpg (n_step=10)`` where its settings differ from the recipe."""
  return f"{row['agent']} ({row['config']})" if row.get("config") else row["agent"]


def comparison_markdown(comparison) -> str:
  lines = ["| task | agent | frames | risk | metric | seeds | neutral | risk-averse | difference | 95% interval |",
           "|---|---|---|---|---|---|---|---|---|---|"]
  for c in comparison:
    mark = " *" if c["excludes_zero"] else ""
    lines.append(f"| {c['task']} | {agent_label(c)} | {c.get('frames', '')} | {c['risk']} | {c['metric']} | "
                 f"{c['seeds']} | "
                 f"{c['baseline_mean']:.2f} | {c['risk_mean']:.2f} | {c['difference']:+.2f}{mark} | "
                 f"[{c['ci_low']:+.2f}, {c['ci_high']:+.2f}] |")
  return "\n".join(lines) + ("\n\n(* the interval excludes 0; paired by seed, percentile bootstrap over seeds; "
                              f"never marked below {MIN_SEEDS} seeds, where it is only the seeds' range)\n")


# Which way is better for each compared metric (issue 17's targets: a higher CVaR-0.1, fewer risky events).
HIGHER_IS_BETTER = {"return_mean": True, "return_cvar_0.1": True, "risk_events_per_episode": False}


def fixed_arm(range_arm: str, level: float, risks) -> str:
  """The fixed-level arm among ``risks`` that a conditioned arm at ``level`` is held against: ``cvar0.1`` for
  ``cvar:0.05..1~log`` at 0.1; at CVaR's level 1 (the mean) ``cvar1`` if it was trained, else ``neutral``; None if
  neither is among ``risks``."""
  spec, _ = split_sampling(range_arm)
  fixed = level_spec(spec, f"{level:g}")
  if fixed in risks:
    return fixed
  if spec.startswith("cvar:") and level == 1.0 and "neutral" in risks:
    return "neutral"
  return None


def conditioned_vs_fixed(rows, metrics=COMPARED, num_resamples: int = 10000):
  """Issue 17's check, one row per (task, agent, conditioned arm, level, metric) that has a fixed arm at that level:
  the conditioned actor's mean over its seeds against the fixed arm's mean and the 95% percentile bootstrap interval
  of that mean over the fixed arm's seeds; ``verdict`` is ``within``, ``better`` (above the interval for a return,
  below it for risky events) or ``worse``, and ``ok`` is True unless worse. Fewer than MIN_SEEDS fixed seeds give no
  verdict (the interval is only their range)."""
  risks = {r["risk"] for r in rows}
  out = []
  for task, agent, label in sorted({(r["task"], r["agent"], r["risk"]) for r in rows if "@" in r["risk"]}):
    range_arm, level = split_level(label)
    fixed = fixed_arm(range_arm, level, risks)
    if fixed is None:
      continue
    cond = [r for r in rows if (r["task"], r["agent"], r["risk"]) == (task, agent, label)]
    base = [r for r in rows if (r["task"], r["agent"], r["risk"]) == (task, agent, fixed)]
    if not cond or not base:
      continue
    for metric in metrics:
      # the same percentile bootstrap of a mean over seeds, here of the fixed arm's values (nothing to pair)
      fixed_mean, low, high = paired_bootstrap([r[metric] for r in base], num_resamples)
      value = float(np.mean([r[metric] for r in cond]))
      above, below = value > high, value < low
      if len(base) < MIN_SEEDS:
        verdict = "too few seeds"
      elif not (above or below):
        verdict = "within"
      else:
        verdict = "better" if above == HIGHER_IS_BETTER[metric] else "worse"
      out.append({"task": task, "agent": agent, "conditioned": range_arm, "level": level, "metric": metric,
                  "fixed": fixed, "fixed_seeds": len(base), "conditioned_seeds": len(cond),
                  "fixed_mean": fixed_mean, "fixed_ci_low": low, "fixed_ci_high": high, "conditioned_mean": value,
                  "verdict": verdict, "ok": verdict in ("within", "better")})
  return out


def is_monotone(levels, values, higher_is_better: bool) -> bool:
  """True when a lower level never gives a worse value: along increasing levels, a metric where higher is better
  never rises, and one where lower is better (risky events) never falls (ties allowed)."""
  v = np.asarray(values, np.float64)[np.argsort(np.asarray(levels, np.float64))]
  steps = np.diff(v)
  return bool(np.all(steps <= 0.0) if higher_is_better else np.all(steps >= 0.0))


def level_curves(check, metrics=("return_cvar_0.1", "risk_events_per_episode")):
  """Per (task, agent, conditioned arm, metric) of :func:`conditioned_vs_fixed`'s rows: the levels, the
  conditioned and the fixed means along them, and whether each curve is monotone (:func:`is_monotone`). Only the
  tail's metrics by default: the mean return is expected to rise with the level, not to fall."""
  out = []
  for key in sorted({(c["task"], c["agent"], c["conditioned"], c["metric"]) for c in check
                     if c["metric"] in metrics}):
    group = sorted((c for c in check if (c["task"], c["agent"], c["conditioned"], c["metric"]) == key),
                   key=lambda c: c["level"])
    levels = [c["level"] for c in group]
    better = HIGHER_IS_BETTER[key[3]]
    out.append({"task": key[0], "agent": key[1], "conditioned": key[2], "metric": key[3], "levels": levels,
                "conditioned_means": [c["conditioned_mean"] for c in group],
                "fixed_means": [c["fixed_mean"] for c in group],
                "conditioned_monotone": is_monotone(levels, [c["conditioned_mean"] for c in group], better),
                "fixed_monotone": is_monotone(levels, [c["fixed_mean"] for c in group], better)})
  return out


def training_cost(rows):
  """Issue 17's cost target, per (task, agent, conditioned arm): for each seed, the conditioned run's training
  seconds over the mean of that seed's fixed-level runs that have a train.csv (run in the same sweep, two at a time,
  so under the same load); the median and range of that ratio over seeds."""
  out = []
  for task, agent, label in sorted({(r["task"], r["agent"], split_level(r["risk"])[0]) for r in rows
                                    if "@" in r["risk"]}):
    ratios = []
    for seed in sorted({r["seed"] for r in rows}):
      mine = [r for r in rows if (r["task"], r["agent"], r["seed"]) == (task, agent, seed)]
      cond = [r["train_seconds"] for r in mine if split_level(r["risk"])[0] == label]
      fixed = [r["train_seconds"] for r in mine if "@" not in r["risk"] and np.isfinite(r["train_seconds"])]
      if cond and fixed and np.isfinite(cond[0]):
        ratios.append(cond[0] / float(np.mean(fixed)))
    if ratios:
      out.append({"task": task, "agent": agent, "conditioned": label, "seeds": len(ratios),
                  "median": float(np.median(ratios)), "low": float(min(ratios)), "high": float(max(ratios))})
  return out


def conditioned_markdown(check, curves, cost=()) -> str:
  """The check as a table, one line per curve, and one per training cost (:func:`training_cost`)."""
  lines = ["| task | agent | conditioned | level | metric | fixed arm (seeds) | fixed mean [95% interval] | "
           "conditioned mean (seeds) | verdict |", "|---|---|---|---|---|---|---|---|---|"]
  for c in check:
    lines.append(f"| {c['task']} | {c['agent']} | {c['conditioned']} | {c['level']:g} | {c['metric']} | "
                 f"{c['fixed']} ({c['fixed_seeds']}) | {c['fixed_mean']:.2f} [{c['fixed_ci_low']:.2f}, "
                 f"{c['fixed_ci_high']:.2f}] | {c['conditioned_mean']:.2f} ({c['conditioned_seeds']}) | "
                 f"{c['verdict']} |")
  lines.append("")
  for c in curves:
    fmt = lambda values: " / ".join(f"{v:.2f}" for v in values)
    lines.append(f"- {c['task']}, {c['agent']}, {c['conditioned']}, {c['metric']} at levels "
                 f"{' / '.join(f'{v:g}' for v in c['levels'])}: conditioned {fmt(c['conditioned_means'])} "
                 f"(monotone: {c['conditioned_monotone']}), fixed {fmt(c['fixed_means'])} "
                 f"(monotone: {c['fixed_monotone']})")
  for c in cost:
    lines.append(f"- training time, {c['task']}, {c['agent']}, {c['conditioned']} over the same seed's fixed-level "
                 f"runs: {c['median']:.2f}x median ({c['low']:.2f}-{c['high']:.2f}, {c['seeds']} seeds)")
  return "\n".join(lines) + ("\n\n(verdict: the conditioned mean over seeds against the 95% percentile bootstrap "
                              "interval of the fixed arm's mean over its seeds; better = above it for a return, below "
                              "it for risky events; monotone: a lower level never worse)\n")
