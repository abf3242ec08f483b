"""Where learned point-mass policies go on ``point_mass_risky``: through the penalty band, or around it, and how fast.

  python benchmarks/risky_paths.py --workdirs=runs/risk_tradeoff_recipe/point_mass_risky_d4pg_neutral_seed0,\
runs/risk_tradeoff_recipe/point_mass_risky_d4pg_cvar0.1_seed0 --episodes=50 --out=benchmarks/results/risky_paths.json

Each run folder's latest policy (deterministic, each action held for the run's action repeat) runs ``--episodes``
episodes of ``point_mass_risky`` from seeded start states; the position of every control step is recorded. Printed per
run: the mean and CVaR-0.1 of the episode return, penalties per episode, control steps inside the band per episode,
the share of episodes that enter the band, the mean |y| where the path crosses x = 0 (the band is |y| <= 0.24, the
arena's wall is at 0.3), the mean speed inside the band, and the control steps until x >= 0.25 (the goal side). It
tells a risk-averse actor that goes around (|y| > 0.24 at x = 0, no band steps) from one that slows down inside the
band (more band steps than the neutral actor, so more penalty draws). ``--out`` also writes the paths of the first
ten episodes per run as a PNG beside the JSON.
"""
import json
import os
import sys

from absl import app, flags

FLAGS = flags.FLAGS
flags.DEFINE_list("workdirs", [], "Run folders of launch/run.py trained on point_mass_risky (a fixed risk level).")
flags.DEFINE_integer("episodes", 50, "Episodes per run.")
flags.DEFINE_integer("seed", 4321, "Seed of the start states and the penalty draws.")
flags.DEFINE_string("out", "", "Write the summary here as JSON (and a .md table and a .png of paths beside it).")

TASK = "point_mass_risky"
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from risky_path_stats import markdown, path_stats, rollout, summarise  # noqa: E402  (flag-free, so tests load it)


def plot(paths, band_half_width, band_half_height, out):
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  cols = min(4, len(paths))
  rows = -(-len(paths) // cols)
  fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.4 * rows), squeeze=False)
  for ax in axes.flat[len(paths):]:
    ax.axis("off")
  for ax, (name, runs) in zip(axes.flat, paths.items()):
    ax.add_patch(plt.Rectangle((-band_half_width, -band_half_height), 2 * band_half_width, 2 * band_half_height,
                               color="tab:red", alpha=0.25))
    for p in runs:
      ax.plot(p[:, 0], p[:, 1], lw=0.8)
    ax.set(xlim=(-0.3, 0.3), ylim=(-0.3, 0.3), aspect="equal", title=name.replace("point_mass_risky_", ""))
    ax.title.set_fontsize(8)
  fig.tight_layout()
  fig.savefig(out + ".tmp.png", dpi=110)
  os.replace(out + ".tmp.png", out)


def main(argv):
  del argv
  import jax
  import risk
  from agents import runs
  from sdpg_control import envs, specs
  from sdpg_control.experiments import sweep

  rows, paths = [], {}
  for workdir in FLAGS.workdirs:
    try:
      saved, agent_config, builder = runs.read(workdir)
      trained_on = saved["experiment"]["task"]
      if trained_on != TASK:
        raise ValueError(f"{workdir!r} was trained on {trained_on!r}; this script reads {TASK!r} runs only")
      measure = risk.parse(saved["risk"])
      if isinstance(measure, risk.RiskRange):
        raise ValueError(f"{workdir!r} is a conditioned run ({saved['risk']!r}); pass fixed-level runs")
      env = envs.make_environment(TASK, FLAGS.seed)
      spec = specs.make_environment_spec(env)
      learner, checkpoint = runs.restore(workdir, builder, spec, measure)
    except (ValueError, runs.RunFolderError) as e:
      print(f"error: {e}", file=sys.stderr)
      sys.exit(2)
    repeat = saved["experiment"]["action_repeat"]
    policy = jax.jit(builder.make_policy(spec, evaluation=True))
    params = learner.get_variables(["policy"])[0]
    task = env.task
    episodes, kept = [], []
    for i in range(FLAGS.episodes):
      positions, rewards, band = rollout(env, policy, params, repeat)
      episodes.append(path_stats(positions, rewards, band, task.penalty, task.goal_x, task.band_half_height))
      if i < 10:
        kept.append(positions)
    name = os.path.basename(os.path.normpath(workdir))
    rows.append({"run": name, "checkpoint": checkpoint, **summarise(episodes)})
    paths[name] = kept
    print(markdown(rows[-1:]).splitlines()[-1], flush=True)
  text = markdown(rows)
  print(text)
  if FLAGS.out:
    os.makedirs(os.path.dirname(FLAGS.out) or ".", exist_ok=True)
    summary = {"command": "python " + " ".join(sys.argv), "episodes": FLAGS.episodes, "seed": FLAGS.seed,
               "rows": rows}
    base = os.path.splitext(FLAGS.out)[0]
    for name, content in ((FLAGS.out, json.dumps(summary, indent=2)), (base + ".md", text)):
      sweep.atomic_write(name, content)
    from sdpg_control.envs.risky import RiskyPointMass
    plot(paths, RiskyPointMass.band_half_width, RiskyPointMass.band_half_height, base + ".png")


if __name__ == "__main__":
  app.run(main)
