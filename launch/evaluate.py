"""Evaluate a trained policy from a run folder: risk report, return histogram, and how well the critic knows its risk.

  python launch/evaluate.py --workdir=runs/<name> --episodes=100
  python launch/evaluate.py --workdir=runs/<name> --critic_samples=200 --risk=cvar0.25 --task=walker_run

Loads the latest (or --checkpoint) checkpoint and runs seeded deterministic episodes. Writes into
``<workdir>/evaluation/``: report.json, returns_histogram.png, critic_vs_monte_carlo.png (and video.gif with --video).
"""
import os
import sys

from absl import app, flags, logging

FLAGS = flags.FLAGS
flags.DEFINE_string("workdir", None, "The run folder written by launch/run.py.")
flags.DEFINE_string("checkpoint", None, "A checkpoint file (default: the latest in <workdir>/checkpoints).")
flags.DEFINE_integer("episodes", 100, "Deterministic evaluation episodes.")
flags.DEFINE_integer("seed", 12345, "Seed of the evaluation environment.")
flags.DEFINE_integer("critic_samples", 200, "SDPG: return samples drawn from each generator of the critic per "
                     "initial state (pooled over its generators: 400 with the recipe's two).")
flags.DEFINE_string("risk", None, "Also report the critic's view under this risk measure (e.g. cvar0.25). For a run "
                    "trained with a risk range (--risk=cvar:0.05..1): the level to evaluate the actor at (default: "
                    "the range's upper end).")
flags.DEFINE_list("risk_levels", None, "For a run trained with a risk range: evaluate the actor at each of these "
                  "levels (e.g. 0.05,0.1,0.25,0.5,1) and write risk_levels.csv and risk_levels.png.")
flags.DEFINE_string("task", None, "Evaluate on this task instead (same observation and action spec).")
flags.DEFINE_bool("video", False, "Render the first episode to video.gif. The offscreen renderer is chosen "
                  "automatically (EGL, then OSMesa; MUJOCO_GL overrides); without one the rest still runs.")
flags.DEFINE_string("out", None, "Output folder (default: <workdir>/evaluation[_<task>]).")


def fail(message: str):
  print(f"error: {message}", file=sys.stderr)
  sys.exit(2)


def main(argv):
  user_gl = os.environ.get("MUJOCO_GL")  # read before sdpg_control sets its headless default
  if len(argv) > 1:
    fail(f"unexpected arguments {argv[1:]}")
  if not FLAGS.workdir:
    fail("--workdir is required")
  if FLAGS.episodes < 1:
    fail(f"--episodes must be >= 1, got {FLAGS.episodes}")
  renderer = None
  if FLAGS.video:  # before MuJoCo is imported: it reads MUJOCO_GL once
    from sdpg_control import rendering
    renderer = rendering.select_backend(user_gl)
  import risk
  from agents import runs
  from sdpg_control import conditioning, envs, evaluation, specs
  from sdpg_control.experiments.run_experiment import _write_json

  try:
    saved, agent_config, builder = runs.read(FLAGS.workdir)
  except runs.RunFolderError as e:
    fail(str(e))
  for name in ("episodes", "critic_samples"):
    if FLAGS[name].value < 1:
      fail(f"--{name} must be >= 1, got {FLAGS[name].value}")
  exp = saved["experiment"]
  try:
    extra = risk.parse(FLAGS.risk) if FLAGS.risk else None
  except ValueError as e:
    fail(str(e))
  train_measure = runs.measure(saved)
  conditioned = isinstance(train_measure, risk.RiskRange)
  try:
    level, extra, levels = conditioning.evaluation_levels(train_measure, extra, FLAGS.risk_levels or ())
  except ValueError as e:
    fail(str(e))
  task = FLAGS.task or exp["task"]

  def environment(name, seed, at_level):
    env = envs.make_environment(name, seed, exp["action_repeat"], exp["time_limit"])
    return conditioning.LevelObservation(env, train_measure, level=at_level) if conditioned else env

  try:
    env = environment(task, FLAGS.seed, level)
  except envs.UnknownTaskError as e:
    fail(str(e))
  spec = specs.make_environment_spec(env)
  train_spec = specs.make_environment_spec(environment(exp["task"], 0, level))
  if (spec.obs_dim, spec.act_dim) != (train_spec.obs_dim, train_spec.act_dim):
    fail(f"task {task!r} has observation/action sizes {(spec.obs_dim, spec.act_dim)}, the policy was trained on "
         f"{exp['task']!r} with {(train_spec.obs_dim, train_spec.act_dim)}")
  try:
    learner, path = runs.restore(FLAGS.workdir, builder, spec, train_measure, FLAGS.checkpoint)
  except runs.RunFolderError as e:
    fail(str(e))
  policy_params, critic_params = learner.get_variables(["policy", "critic"])
  out = FLAGS.out or os.path.join(FLAGS.workdir, "evaluation" if task == exp["task"] else f"evaluation_{task}")
  os.makedirs(out, exist_ok=True)

  policy_fn = builder.make_policy(spec, evaluation=True)
  actor_measure = train_measure.measure(level) if conditioned else train_measure
  episodes, critic, (values, weights, dist) = _evaluate(env, builder, spec, policy_fn, policy_params, critic_params,
                                                        agent_config.discount, [actor_measure] + ([extra] if extra
                                                                                                   else []))
  report = risk.episode_risk_report(episodes["returns"], seed=FLAGS.seed)
  policy = {"saturated_action_fraction": episodes["saturated_fraction"],
            "saturation_level": evaluation.SATURATION_LEVEL}
  report.update({"task": task, "trained_on": exp["task"], "agent": saved["agent"], "risk": str(train_measure),
                 "checkpoint": path, "critic": critic, "policy": policy})
  if conditioned:
    report["level"] = level
  if "risk_events" in episodes:
    report["risk_events"] = evaluation.risk_event_report(episodes["risk_events"], episodes["lengths"])
  _write_json(os.path.join(out, "report.json"), report)
  _plots(out, episodes, values, weights, dist)
  print(risk.format_report(report))
  if "risk_events" in report:
    ev = report["risk_events"]
    print(f"risky events: {ev['per_episode_mean']:.2f} +- {ev['per_episode_std']:.2f} per episode, "
          f"{100 * ev['episodes_with_any']:.0f}% of episodes with any, {ev['per_step']:.4f} per step")
  print(f"critic at the initial states: W1(predicted, Monte-Carlo) = {critic['w1_predicted_vs_monte_carlo']:.3f}; "
        f"predicted mean {critic['predicted_mean']:.2f}, Monte-Carlo discounted mean "
        f"{critic['monte_carlo_discounted_mean']:.2f} up to the time limit, "
        f"{critic['monte_carlo_bootstrapped_mean']:.2f} with the critic's value of the rest "
        f"(weight {critic['tail_factor_mean']:.3f})")
  print(f"policy: {100 * policy['saturated_action_fraction']:.1f}% of action components saturated "
        f"(|a| > {evaluation.SATURATION_LEVEL}, where tanh' < 0.01)")
  if levels:
    rows = []
    for value in levels:
      at = train_measure.measure(value)
      eps, crit, _ = _evaluate(environment(task, FLAGS.seed, value), builder, spec, policy_fn, policy_params,
                               critic_params, agent_config.discount, [at])
      row = {"level": value, "return_mean": float(eps["returns"].mean()),
             "return_cvar_0.1": float(risk.RiskMeasure("cvar", 0.1).from_samples(eps["returns"])),
             "risk_events_per_episode": float(eps["risk_events"].mean()) if "risk_events" in eps else float("nan"),
             "predicted_mean": crit["predicted_mean"], "predicted_risk": crit[f"predicted_{at}"],
             "predicted_pooled_risk": crit[f"predicted_pooled_{at}"],
             "monte_carlo_discounted_mean": crit["monte_carlo_discounted_mean"],
             "monte_carlo_risk": crit[f"monte_carlo_{at}"],
             "monte_carlo_bootstrapped_mean": crit["monte_carlo_bootstrapped_mean"],
             "monte_carlo_bootstrapped_risk": crit[f"monte_carlo_bootstrapped_{at}"]}
      rows.append(row)
      print(f"level {value:g}: return {row['return_mean']:.1f}, CVaR-0.1 {row['return_cvar_0.1']:.1f}, risky events "
            f"{row['risk_events_per_episode']:.2f}/episode; critic {at} {row['predicted_risk']:.2f} "
            f"(Monte-Carlo {row['monte_carlo_risk']:.2f})")
    from sdpg_control.experiments import sweep
    sweep.write_csv(os.path.join(out, "risk_levels.csv"), rows)
    _plot_levels(out, rows, train_measure)
  if FLAGS.video:
    _video(task, exp, builder, spec, policy_params, out, renderer)
  print(f"written to {out}")


def _evaluate(env, builder, spec, policy_fn, policy_params, critic_params, discount, measures):
  """Deterministic episodes on ``env`` and the critic's view at their initial states: (episodes, critic dict,
  (pooled values, weights, distribution))."""
  import numpy as np
  from sdpg_control import evaluation
  episodes = evaluation.run_episodes(env, policy_fn, policy_params, FLAGS.episodes, discount, FLAGS.seed)
  dist = builder.return_distribution(spec, critic_params, episodes["initial_observations"],
                                     episodes["initial_actions"], FLAGS.seed, FLAGS.critic_samples)
  tail = builder.return_distribution(spec, critic_params, episodes["last_observations"], episodes["last_actions"],
                                     FLAGS.seed, FLAGS.critic_samples)
  boot = evaluation.bootstrapped_returns(episodes["discounted_returns"], episodes["tail_factors"],
                                         evaluation.state_means(tail))
  critic = evaluation.critic_report(dist, episodes["discounted_returns"], measures, bootstrapped=boot)
  critic.update({"discount": discount, "atoms": None if dist.atoms is None else len(dist.atoms),
                 "samples_per_state": dist.samples.shape[-1] if dist.samples is not None else None,
                 "tail_factor_mean": float(np.mean(episodes["tail_factors"]))})
  values, weights = evaluation.pooled_prediction(dist)
  return episodes, critic, (values, weights, dist)


def _plot_levels(out, rows, measure):
  """The trade-off curve of a conditioned actor: return mean and CVaR-0.1 (and risky events) against the level."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import numpy as np
  x = [r["level"] for r in rows]
  fig, ax = plt.subplots(figsize=(6, 4))
  ax.plot(x, [r["return_mean"] for r in rows], marker="o", label="mean return")
  ax.plot(x, [r["return_cvar_0.1"] for r in rows], marker="s", linestyle="--", label="CVaR-0.1 of returns")
  ax.set_xlabel(f"{measure.name} level the actor is conditioned on")
  ax.set_ylabel("episode return")
  events = [r["risk_events_per_episode"] for r in rows]
  if not np.all(np.isnan(events)):
    twin = ax.twinx()
    twin.plot(x, events, color="C3", marker="^", linestyle=":", label="risky events / episode")
    twin.set_ylabel("risky events per episode")
    twin.legend(loc="lower right")
  ax.legend(loc="upper left")
  ax.set_title(f"one actor, trained on {measure}")
  fig.tight_layout()
  tmp = os.path.join(out, "risk_levels.tmp.png")
  fig.savefig(tmp, dpi=100)
  plt.close(fig)
  os.replace(tmp, os.path.join(out, "risk_levels.png"))


def _plots(out, episodes, values, weights, dist):
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import numpy as np
  fig, ax = plt.subplots(figsize=(6, 4))
  ax.hist(episodes["returns"], bins=min(30, max(5, len(episodes["returns"]) // 3)))
  ax.set_xlabel("episode return")
  ax.set_ylabel("episodes")
  fig.tight_layout()
  fig.savefig(os.path.join(out, "returns_histogram.png"), dpi=100)
  plt.close(fig)
  fig, ax = plt.subplots(figsize=(6, 4))
  mc = episodes["discounted_returns"]
  lo, hi = min(values.min(), mc.min()), max(values.max(), mc.max())
  bins = np.linspace(lo, hi + 1e-6, 41)
  ax.hist(values, bins=bins, weights=weights, alpha=0.5, density=True, label="critic (initial states)")
  ax.hist(mc, bins=bins, alpha=0.5, density=True, label="Monte-Carlo discounted returns")
  ax.set_xlabel("discounted return")
  ax.legend()
  fig.tight_layout()
  fig.savefig(os.path.join(out, "critic_vs_monte_carlo.png"), dpi=100)
  plt.close(fig)


def _video(task, exp, builder, spec, policy_params, out, renderer):
  """Renders one episode; when no OpenGL backend works, says how to get one (the rest has been written)."""
  import jax
  import numpy as np
  from sdpg_control import envs, rendering
  if renderer is None:
    print(f"video skipped: no offscreen renderer works on this machine. Install one with: {rendering.INSTALL_HINT}",
          file=sys.stderr)
    return
  try:
    env = envs.make_environment(task, FLAGS.seed, exp["action_repeat"], exp["time_limit"])
    policy = jax.jit(builder.make_policy(spec, evaluation=True))
    frames, timestep = [], env.reset()
    while not timestep.last():
      frames.append(env.physics.render(height=240, width=320, camera_id=0))
      timestep = env.step(np.asarray(policy(policy_params, jax.random.PRNGKey(0), timestep.observation)))
  except Exception as e:  # dm_control raises several types when the renderer fails
    print(f"video skipped: MUJOCO_GL={renderer} failed ({type(e).__name__}: {e}). Install a renderer with: "
          f"{rendering.INSTALL_HINT}", file=sys.stderr)
    return
  rendering.write_gif(frames[::2], os.path.join(out, "video.gif"))
  print(f"video: {os.path.join(out, 'video.gif')} ({len(frames)} frames, MUJOCO_GL={renderer})", file=sys.stderr)


if __name__ == "__main__":
  logging.set_verbosity(logging.WARNING)
  app.run(main)
