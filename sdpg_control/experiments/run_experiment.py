"""The single-process training driver: act, store, learn at a fixed ratio, evaluate, checkpoint, resume."""
import csv
import dataclasses
import json
import os
import sys
import time
from typing import Optional

import jax
import numpy as np

import risk
from sdpg_control import (actors, checkpointing, conditioning, core, counting, environment_loop, envs, evaluation,
                          loggers, specs)
from sdpg_control.envs import risky, state as env_state
from sdpg_control.experiments import provenance
from sdpg_control.experiments.builder import AgentBuilder
from sdpg_control.experiments.config import (RUN_FORMAT, ExperimentConfig, RunFormatError, saved_agent_config,
                                             target_lag_frames, upgrade_run_description)
from sdpg_control.replay import NStepAdder, RateLimiter, ReplayBuffer

CSV_LABELS = ("train", "eval", "learner")


class DivergenceError(RuntimeError):
  """Training produced a non-finite loss or gradient: the update number, the metric and its value are in the text."""


def first_non_finite(metrics: dict):
  """The (name, value) of the first non-finite metric (in name order), or None when every metric is finite."""
  for name in sorted(metrics):
    value = float(metrics[name])
    if not np.isfinite(value):
      return name, value
  return None


class LearningActor(core.Actor):
  """The training actor: acts with exploration, feeds the adder, and runs the learner updates that are due.

  The rate limiter decides from counts alone (transitions inserted, updates done), so the learner/actor ratio is a
  config value and a resumed run schedules exactly the same updates.
  """

  def __init__(self, actor: actors.FeedForwardActor, learner: core.Learner, limiter: RateLimiter,
               counter: counting.Counter, logger: loggers.Logger, log_every: int, update_period: int = 1):
    self._actor, self._learner, self._limiter = actor, learner, limiter
    self._update_period = update_period
    self._counter, self._logger, self._log_every = counter, logger, max(1, log_every)
    self.last_metrics: dict = {}

  def select_action(self, observation):
    return self._actor.select_action(observation)

  def observe_first(self, timestep):
    self._actor.observe_first(timestep)

  def observe(self, action, next_timestep):
    self._actor.observe(action, next_timestep)

  def update(self):
    """Runs the due updates; raises DivergenceError at the first one whose loss or gradient norm is not finite
    (finite losses and gradients keep the parameters finite, so the metrics are the whole check)."""
    inserts = self._counter.get("inserts")
    if inserts % self._update_period:
      return                                # update_period P > 1: the due updates wait for the P-th insert
    due = self._limiter.updates_due(inserts, self._counter.get("learner_steps"))
    while due > 0:
      # Up to the next learner.csv row at most, so the row's metrics and diagnostics are those of its update.
      done = self._counter.get("learner_steps")
      n = min(due, self._log_every - done % self._log_every)
      metrics = self._learner.step_many(n)   # waits for the updates: the loop's time split stays right
      for offset in ([] if all(np.all(np.isfinite(v)) for v in metrics.values()) else range(n)):
        bad = first_non_finite({key: values[offset] for key, values in metrics.items()})
        if bad is not None:
          raise DivergenceError(
              f"training diverged at learner update {done + offset + 1} ({self._counter.get('train_steps')} "
              f"frames): {bad[0]} = {bad[1]}. Hint: lower the learning rates, check the reward scale and the D4PG "
              "support (vmin/vmax), or resume from the last good checkpoint with other settings")
      steps = self._counter.increment(learner_steps=n)["learner_steps"]
      due -= n
      if steps % self._log_every == 0:
        diagnose = getattr(self._learner, "diagnose", None)
        extra = diagnose() if diagnose is not None else {}
        last = {key: values[-1] for key, values in metrics.items()}
        self.last_metrics = {k: float(v) for k, v in {**last, **extra}.items()}
        self._logger.write({"env_steps": self._counter.get("train_steps"), "learner_steps": steps,
                            **self.last_metrics})


class Progress:
  """A live progress line: env steps, steps/s, ETA, the last train and eval returns (time-throttled)."""

  def __init__(self, total: int, every: float = 2.0, stream=None):
    self._total, self._every, self._stream = total, every, stream or sys.stderr
    self._last = 0.0
    self._start_time, self._start_steps = time.monotonic(), None
    self.train_return = self.eval_return = None

  def update(self, steps: int, force: bool = False):
    now = time.monotonic()
    if self._start_steps is None:
      self._start_steps, self._start_time = steps, now
    if not force and now - self._last < self._every:
      return
    self._last = now
    rate = (steps - self._start_steps) / max(now - self._start_time, 1e-9)
    eta = (self._total - steps) / rate if rate > 0 else float("inf")
    eta_text = time.strftime("%H:%M:%S", time.gmtime(eta)) if np.isfinite(eta) else "--:--:--"
    fmt = lambda x: "-" if x is None else f"{x:.1f}"
    line = (f"steps {steps}/{self._total} ({100 * steps / max(self._total, 1):.0f}%) | {rate:.0f} steps/s | "
            f"ETA {eta_text} | train return {fmt(self.train_return)} | eval return {fmt(self.eval_return)}")
    print(line, file=self._stream, flush=True)


class Experiment:
  """A training run in ``workdir``: config.json, train/eval/learner CSVs, checkpoints/, and at the end
  ``eval_report.json`` and ``learning_curve.png``."""

  def __init__(self, config: ExperimentConfig, builder: AgentBuilder, workdir: str, progress: bool = True):
    self.config, self.builder, self.workdir = config, builder, workdir
    self.measure = conditioning.encoded(risk.parse(config.risk), config.level_feature)
    agent_config = builder.config
    seed = config.seed
    self.env = envs.make_environment(config.task, seed, config.action_repeat, config.time_limit)
    self.eval_env = envs.make_environment(config.task, seed + 10_000, config.action_repeat, config.time_limit)
    sample_levels = lambda batch: batch
    self.eval_measure = self.measure  # what evaluations report the critic's view under
    if conditioning.is_conditioned(self.measure):
      # One actor for every level of the range: training episodes draw a level each, evaluation holds the range's
      # upper end (its least risk-averse level), and every replay batch is relabelled with fresh levels.
      sampling = conditioning.resolve_sampling(self.measure, config.level_sampling)
      self.env = conditioning.LevelObservation(self.env, self.measure, seed=seed + 20_000, sampling=sampling)
      self.eval_measure = self.measure.measure(self.measure.high)
      self.eval_env = conditioning.LevelObservation(self.eval_env, self.measure, level=self.measure.high)
      self._level_rng = np.random.default_rng(seed + 30_000)
      sample_levels = lambda batch: conditioning.relabel(batch, self.measure, self._level_rng, sampling)
    self.spec = specs.make_environment_spec(self.env)
    self.counter = counting.Counter()
    self.replay = ReplayBuffer(agent_config.max_replay_size, self.spec.obs_dim, self.spec.act_dim, seed=seed)

    self.adder = NStepAdder(self.insert, agent_config.n_step, agent_config.discount)
    batch_size = agent_config.batch_size
    self.learner = builder.make_learner(self.spec, self.measure, seed,
                                        lambda: sample_levels(self.replay.sample(batch_size)))
    if hasattr(self.learner, "updates_per_call"):
      self.learner.updates_per_call = config.resolved_updates_per_call
    if hasattr(self.learner, "donate_state"):
      # The loop takes the policy's variables afresh at every action and copies what it saves, so the updates can
      # write the new state into the old one's buffers (the same updates; 2% less update time, donation_update.py).
      self.learner.donate_state = True
    self.actor = actors.FeedForwardActor(builder.make_policy(self.spec, evaluation=False), self.learner, seed + 1,
                                         self.adder)
    self.eval_actor = actors.FeedForwardActor(builder.make_policy(self.spec, evaluation=True), self.learner,
                                              seed + 2, adder=None)
    min_replay = config.min_replay_size if config.min_replay_size is not None else agent_config.min_replay_size
    self.limiter = RateLimiter(config.updates_per_insert, max(min_replay, batch_size))
    os.makedirs(workdir, exist_ok=True)
    self.checkpointer = checkpointing.Checkpointer(os.path.join(workdir, "checkpoints"), config.keep_checkpoints)
    self._logs = {label: loggers.CSVLogger(workdir, label) for label in CSV_LABELS}
    self.learning_actor = LearningActor(self.actor, self.learner, self.limiter, self.counter, self._logs["learner"],
                                        config.learner_log_every, config.update_period)
    self.train_loop = environment_loop.EnvironmentLoop(self.env, self.learning_actor, self.counter,
                                                       label="train", frames_per_step=config.action_repeat)
    self.eval_counter = counting.Counter()
    self.eval_recorder = evaluation.EpisodeRecorder(self.eval_actor, agent_config.discount)
    self.eval_loop = environment_loop.EnvironmentLoop(self.eval_env, self.eval_recorder, self.eval_counter,
                                                      label="eval", should_update=False,
                                                      frames_per_step=config.action_repeat)
    self.progress = Progress(config.num_steps) if progress else None
    self._next_eval = 0
    self._last_checkpoint = 0

  def insert(self, transition) -> None:
    """Stores one n-step transition and counts it (the rate limiter reads the count)."""
    self.replay.add(transition)
    self.counter.increment(inserts=1)

  # --- the resolved config --------------------------------------------------------------------------------------
  def describe(self) -> dict:
    return {"format": RUN_FORMAT, "experiment": dataclasses.asdict(self.config), "agent": self.builder.name,
            "target_lag_frames": target_lag_frames(self.builder.config, self.config),
            "agent_config": dataclasses.asdict(self.builder.config), "risk": str(self.measure),
            "task_rule": risky.penalty_rule(self.env), "jax": jax.__version__}

  def write_config(self) -> None:
    """config.json: :meth:`describe` and ``code``, the commits that trained the run (``provenance``; a resumed
    run keeps the earlier entries). Atomic."""
    path = os.path.join(self.workdir, "config.json")
    history = None
    try:
      with open(path) as f:
        history = json.load(f).get("code")
    except (OSError, ValueError, AttributeError):
      pass                                   # a new run folder (or an unreadable copy, which this one replaces)
    described = self.describe()
    described["code"] = provenance.extend_history(history if isinstance(history, list) else None,
                                                  provenance.code_version(), self.counter.get("train_steps"))
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
      json.dump(described, f, indent=2)
    os.replace(tmp, path)

  # --- checkpoints ----------------------------------------------------------------------------------------------
  def _checkpoint_tree(self) -> dict:
    learner_leaves, treedef = jax.tree_util.tree_flatten(self.learner.save())
    return {
        "describe": json.dumps(self.describe(), sort_keys=True),
        "learner": {"leaves": [np.asarray(x) if hasattr(x, "shape") else x for x in learner_leaves],
                    "treedef": str(treedef)},
        "replay": self.replay.save(), "adder": self.adder.save(), "actor": self.actor.save(),
        "eval_actor": self.eval_actor.save(), "counter": self.counter.save(),
        "eval_counter": self.eval_counter.save(),
        "env": env_state.get_random_state(self.env), "eval_env": env_state.get_random_state(self.eval_env),
        "schedule": {"next_eval": self._next_eval, "last_checkpoint": self._last_checkpoint},
        **({"level_rng": self._level_rng.bit_generator.state} if conditioning.is_conditioned(self.measure) else {}),
    }

  def save_checkpoint(self) -> str:
    self._last_checkpoint = self.counter.get("train_steps")
    return self.checkpointer.save(self._last_checkpoint, self._checkpoint_tree())

  def restore(self, path: Optional[str] = None) -> str:
    """Restores the latest (or the given) checkpoint; raises CheckpointError and changes nothing on failure."""
    path = path or self.checkpointer.latest()
    if path is None:
      raise checkpointing.CheckpointError(f"no checkpoint in {self.checkpointer.directory}")
    tree = checkpointing.load(path)
    try:
      saved = upgrade_run_description(json.loads(tree["describe"]), path)
    except RunFormatError as e:
      raise checkpointing.CheckpointError(str(e)) from None
    mine = json.loads(json.dumps(self.describe()))  # tuples become lists, as in the saved copy
    if saved["agent"] == mine["agent"]:   # the saved agent config as read back: fields added since at their defaults
      try:
        saved["agent_config"] = json.loads(json.dumps(dataclasses.asdict(
            saved_agent_config(type(self.builder.config), saved))))
      except (TypeError, ValueError) as e:
        raise checkpointing.CheckpointError(f"{path}: checkpoint's agent config cannot be read: {e}") from None
    for key in ("agent", "agent_config", "risk"):
      if saved[key] != mine[key]:
        raise checkpointing.CheckpointError(
            f"{path}: checkpoint is incompatible with this run: {key} is {saved[key]!r}, this run has {mine[key]!r}")
    for key in ("task", "seed", "action_repeat", "time_limit", "level_feature"):
      if saved["experiment"][key] != mine["experiment"][key]:
        raise checkpointing.CheckpointError(
            f"{path}: checkpoint is incompatible with this run: {key} is {saved['experiment'][key]!r}, this run has "
            f"{mine['experiment'][key]!r}")
    if saved.get("task_rule") != mine["task_rule"]:
      rule = lambda r: r if r is None else dict(sorted(r.items()))  # noqa: E731
      before = " (recorded by no run before 2026-12-18, when point_mass_risky's rule changed)" \
          if "task_rule" not in saved else ""
      raise checkpointing.CheckpointError(
          f"{path}: checkpoint is incompatible with this run: the task's penalty rule is "
          f"{rule(saved.get('task_rule'))!r}{before}, this run has {rule(mine['task_rule'])!r}; start a new run folder")
    restore_learner(self.learner, tree, path)
    self.replay.restore(tree["replay"])
    self.adder.restore(tree["adder"])
    self.actor.restore(tree["actor"])
    self.eval_actor.restore(tree["eval_actor"])
    self.counter.restore(tree["counter"])
    self.eval_counter.restore(tree["eval_counter"])
    env_state.set_random_state(self.env, tree["env"])
    env_state.set_random_state(self.eval_env, tree["eval_env"])
    if conditioning.is_conditioned(self.measure):
      self._level_rng.bit_generator.state = tree["level_rng"]
    self._next_eval = int(tree["schedule"]["next_eval"])
    self._last_checkpoint = int(tree["schedule"]["last_checkpoint"])
    self._truncate_logs(self.counter.get("train_steps"))
    return path

  def _truncate_logs(self, env_steps: int) -> None:
    """Drops the CSV rows logged after the checkpoint (a killed run logged them; the resumed run logs them again)."""
    for label, logger in self._logs.items():
      logger.close()
      path = logger.path
      if not os.path.exists(path):
        continue
      with open(path, newline="") as f:
        rows = list(csv.reader(f))
      if not rows or "env_steps" not in rows[0]:
        continue
      column = rows[0].index("env_steps")
      kept = [rows[0]] + [r for r in rows[1:] if r and float(r[column]) <= env_steps]
      tmp = path + ".tmp"
      with open(tmp, "w", newline="") as f:
        csv.writer(f).writerows(kept)
      os.replace(tmp, path)

  # --- the run --------------------------------------------------------------------------------------------------
  def evaluate(self, num_episodes: int) -> dict:
    """Deterministic episodes: their returns, and what the critic predicts at their start states (the actor's risk
    measure and the mean of the discounted return) beside the Monte-Carlo values of the same episodes."""
    self.eval_recorder.clear()
    results = self.eval_loop.run(num_episodes=num_episodes)
    returns = np.array([r["episode_return"] for r in results])
    row = {"env_steps": self.counter.get("train_steps"), "learner_steps": self.counter.get("learner_steps"),
           "episodes": len(returns), "return_mean": float(returns.mean()), "return_std": float(returns.std()),
           "return_min": float(returns.min()),
           "return_cvar_0.1": float(risk.RiskMeasure("cvar", 0.1).from_samples(returns))}
    if "risk_events" in results[0]:
      row["risk_events_mean"] = float(np.mean([r["risk_events"] for r in results]))
    row.update(self._critic_at_start())
    return row, returns

  def _critic_at_start(self) -> dict:
    """The critic's mean and risk (the actor's measure; a range's at the evaluation level) at the evaluation
    episodes' start states (the risk as the mean over states and of the pooled prediction), and the Monte-Carlo mean and risk of their discounted returns: as summed up to the
    time limit, and with the rest past it taken from the critic (``evaluation.bootstrapped_returns``)."""
    recorder, measure = self.eval_recorder, self.eval_measure
    critic_params = self.learner.get_variables(["critic"])[0]
    dist = self.builder.return_distribution(self.spec, critic_params, np.stack(recorder.first_observations),
                                            np.stack(recorder.first_actions), self.config.seed)
    tail = self.builder.return_distribution(self.spec, critic_params, np.stack(recorder.last_observations),
                                            np.stack(recorder.last_actions), self.config.seed)
    boot = evaluation.bootstrapped_returns(recorder.discounted_returns, recorder.tail_factors,
                                           evaluation.state_means(tail))
    report = evaluation.critic_report(dist, recorder.discounted_returns, [measure], bootstrapped=boot)
    return {"critic_mean_at_start": report["predicted_mean"],
            "monte_carlo_mean_at_start": report["monte_carlo_discounted_mean"],
            "monte_carlo_bootstrapped_mean_at_start": report["monte_carlo_bootstrapped_mean"],
            "critic_risk_at_start": report[f"predicted_{measure}"],
            # the measure of the mixture over the start states: what the Monte-Carlo risk estimates
            "critic_pooled_risk_at_start": report[f"predicted_pooled_{measure}"],
            "monte_carlo_risk_at_start": report[f"monte_carlo_{measure}"],
            "monte_carlo_bootstrapped_risk_at_start": report[f"monte_carlo_bootstrapped_{measure}"]}

  def _evaluate(self, scheduled: bool) -> tuple[dict, np.ndarray]:
    """Runs and logs an evaluation; a scheduled one moves the schedule on. Returns its eval.csv row and returns."""
    steps = self.counter.get("train_steps")
    row, returns = self.evaluate(self.config.eval_episodes)
    self._logs["eval"].write(row)
    if self.progress:
      self.progress.eval_return = row["return_mean"]
    if scheduled:
      self._next_eval = steps + self.config.eval_every
    return row, returns

  def _evaluate_if_due(self) -> None:
    if self.counter.get("train_steps") >= self._next_eval:
      self._evaluate(scheduled=True)

  def run(self) -> dict:
    """Trains until ``num_steps`` env steps, evaluating and checkpointing on schedule; returns the final report."""
    config = self.config
    total = config.num_steps
    self._evaluate_if_due()  # at step 0
    while self.counter.get("train_steps") < total:
      steps = self.counter.get("train_steps")
      try:
        result = self.train_loop.run_episode(max_steps=total - steps)
      except DivergenceError as e:
        self._stop_diverged(e)
      self._logs["train"].write({"env_steps": result["train_steps"], "episodes": result["train_episodes"],
                                 "learner_steps": self.counter.get("learner_steps"),
                                 "episode_return": result["episode_return"],
                                 "episode_length": result["episode_length"],
                                 "steps_per_second": result["steps_per_second"],
                                 "env_seconds": result["env_seconds"], "actor_seconds": result["actor_seconds"],
                                 "update_seconds": result["update_seconds"],
                                 "episode_seconds": result["episode_seconds"],
                                 **({"risk_events": result["risk_events"]} if "risk_events" in result else {})})
      if self.progress:
        self.progress.train_return = result["episode_return"]
        self.progress.update(self.counter.get("train_steps"))
      if self.counter.get("train_steps") >= total:
        break  # the final evaluation and checkpoint follow
      self._evaluate_if_due()  # before the checkpoint, so a resumed run never repeats an evaluation
      if self.counter.get("train_steps") - self._last_checkpoint >= config.checkpoint_every:
        self.save_checkpoint()
    return self._finish()

  def _stop_diverged(self, error: DivergenceError):
    """Closes the logs and re-raises ``error`` naming the last good checkpoint; nothing more is written."""
    for logger in self._logs.values():
      logger.close()
    latest = self.checkpointer.latest()
    where = (f"the last good checkpoint, {latest}, is intact (resume with --resume)" if latest else
             "no checkpoint had been written yet")
    raise DivergenceError(f"{error}; {where}") from None

  def _finish(self) -> dict:
    """The final evaluation and checkpoint, the report and the curve; closes the logs."""
    config = self.config
    if self.progress:
      self.progress.update(self.counter.get("train_steps"), force=True)
    # The final evaluation counts as the scheduled one when one is due, so that extending the run later
    # (--resume with a larger --num_steps) neither repeats nor skips an evaluation; then the final checkpoint.
    row, returns = self._evaluate(scheduled=self.counter.get("train_steps") >= self._next_eval)
    self.save_checkpoint()
    report = risk.episode_risk_report(returns, seed=config.seed)
    report.update({"env_steps": self.counter.get("train_steps"), "task": config.task, "agent": self.builder.name,
                   "risk": str(self.measure)})
    if "risk_events_mean" in row:
      report["risk_events_per_episode"] = row["risk_events_mean"]
    _write_json(os.path.join(self.workdir, "eval_report.json"), report)
    plot_learning_curve(os.path.join(self.workdir, "eval.csv"), os.path.join(self.workdir, "learning_curve.png"),
                        title=f"{self.builder.name} {config.task} {self.measure}")
    for logger in self._logs.values():
      logger.close()
    return report


def restore_learner(learner: core.Learner, tree: dict, path: str) -> None:
  """Restores a learner from a loaded checkpoint, against the structure of the learner's own state."""
  template_leaves, treedef = jax.tree_util.tree_flatten(learner.save())
  if tree["learner"]["treedef"] != str(treedef) or len(tree["learner"]["leaves"]) != len(template_leaves):
    raise checkpointing.CheckpointError(f"{path}: learner state does not match this agent's structure "
                                        "(another agent or other network sizes)")
  try:
    learner.restore(jax.tree_util.tree_unflatten(treedef, tree["learner"]["leaves"]))
  except ValueError as e:
    raise checkpointing.CheckpointError(f"{path}: {e}") from None


def _write_json(path: str, obj) -> None:
  tmp = path + ".tmp"
  with open(tmp, "w") as f:
    json.dump(obj, f, indent=2)
  os.replace(tmp, path)


def plot_learning_curve(eval_csv: str, out_png: str, title: str = "") -> None:
  """Evaluation return (mean, with the min and CVaR_0.1 below it) against env steps."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  with open(eval_csv, newline="") as f:
    rows = list(csv.DictReader(f))
  steps = [float(r["env_steps"]) for r in rows]
  fig, ax = plt.subplots(figsize=(6, 4))
  ax.plot(steps, [float(r["return_mean"]) for r in rows], marker="o", label="mean")
  ax.plot(steps, [float(r["return_cvar_0.1"]) for r in rows], linestyle="--", label="CVaR 0.1")
  ax.set_xlabel("frames (raw simulator steps)")
  ax.set_ylabel("evaluation return")
  ax.set_title(title)
  ax.legend()
  fig.tight_layout()
  tmp = out_png + ".tmp.png"
  fig.savefig(tmp, dpi=100)
  plt.close(fig)
  os.replace(tmp, out_png)
