"""The numbers of ``benchmarks/risky_paths.py`` and ``benchmarks/cliff_holds.py`` (kept free of flags so that tests
load it): one point-mass episode's path through or around ``point_mass_risky``'s penalty band, or where it holds on
``point_mass_cliff``, and a run's summary over episodes."""
import numpy as np


def rollout(env, policy, params, repeat, inner=None, observations=None):
  """One episode: positions [T, 2] and rewards [T] of every control step, and whether each step was in the band.
  ``inner``: the task's environment under a wrapper (``env`` by default); ``observations``: a list that receives the
  observation of every agent step."""
  import jax
  inner = env if inner is None else inner
  task, key = inner.task, jax.random.PRNGKey(0)
  timestep, positions, rewards, band = env.reset(), [], [], []
  while not timestep.last():
    if observations is not None:
      observations.append(np.asarray(timestep.observation))
    action = np.asarray(policy(params, key, timestep.observation))
    for _ in range(repeat):
      timestep = env.step(action)
      positions.append(task.position(inner.physics))
      rewards.append(float(timestep.reward))
      band.append(task.in_band(inner.physics))
      if timestep.last():
        break
  return np.array(positions), np.array(rewards), np.array(band)


def path_stats(positions, rewards, band, penalty, goal_x, band_half_height):
  """One episode's numbers (module docstring); ``crossing_abs_y`` is NaN if the path never reaches x = 0."""
  crossed = np.flatnonzero(positions[:, 0] >= 0.0)
  at_goal = np.flatnonzero(positions[:, 0] >= goal_x)
  speed = np.linalg.norm(np.diff(positions, axis=0), axis=1)  # distance per control step
  in_band_speed = speed[band[1:]]
  return {"return": float(rewards.sum()), "penalties": int(np.sum(band & (rewards == penalty))),
          "band_steps": int(band.sum()), "entered_band": bool(band.any()),
          "crossing_abs_y": float(abs(positions[crossed[0], 1])) if crossed.size else float("nan"),
          "went_around": bool(crossed.size and abs(positions[crossed[0], 1]) > band_half_height),
          "band_speed": float(in_band_speed.mean()) if in_band_speed.size else float("nan"),
          "steps_to_goal": int(at_goal[0] + 1) if at_goal.size else len(rewards)}


def summarise(episodes):
  """The per-run row: means over episodes (NaN-aware where a number may be missing) and CVaR-0.1 of the return."""
  import risk
  returns = np.array([e["return"] for e in episodes])
  mean = lambda key: float(np.nanmean([e[key] for e in episodes])) if any(
      np.isfinite(e[key]) for e in episodes) else float("nan")
  return {"episodes": len(episodes), "return_mean": float(returns.mean()),
          "return_cvar_0.1": float(risk.RiskMeasure("cvar", 0.1).from_samples(returns)),
          "penalties_per_episode": mean("penalties"), "band_steps_per_episode": mean("band_steps"),
          "entered_band_share": mean("entered_band"), "went_around_share": mean("went_around"),
          "crossing_abs_y": mean("crossing_abs_y"), "band_speed": mean("band_speed"),
          "steps_to_goal": mean("steps_to_goal")}


COLUMNS = [("return_mean", "mean return", ".1f"), ("return_cvar_0.1", "CVaR-0.1", ".1f"),
           ("penalties_per_episode", "penalties / ep", ".2f"), ("band_steps_per_episode", "band steps / ep", ".1f"),
           ("entered_band_share", "share entering band", ".2f"), ("went_around_share", "share around", ".2f"),
           ("crossing_abs_y", "abs y at x = 0", ".3f"), ("band_speed", "speed in band (/step)", ".4f"),
           ("steps_to_goal", "steps to x >= 0.25", ".0f")]


def markdown(rows):
  lines = ["| run | " + " | ".join(title for _, title, _ in COLUMNS) + " |", "|" + "---|" * (len(COLUMNS) + 1)]
  for row in rows:
    lines.append(f"| {row['run']} | " + " | ".join(format(row[k], f) for k, _, f in COLUMNS) + " |")
  return "\n".join(lines) + "\n"


def hold_stats(positions, rewards, hazard, penalty):
  """One ``point_mass_cliff`` episode [T] of control steps: where the mass holds (mean and std of x over the second
  half of the episode, when a learned policy has long arrived), slips (penalised steps beyond the hazard's start),
  steps beyond it, and the return."""
  late = positions[len(positions) // 2:, 0]
  return {"return": float(rewards.sum()), "slips": int(np.sum(hazard & (rewards == penalty))),
          "hazard_steps": int(hazard.sum()), "hold_x": float(late.mean()), "hold_x_std": float(late.std())}


def summarise_holds(episodes):
  """The per-run row of ``cliff_holds.py``: means over episodes and CVaR-0.1 of the return."""
  import risk
  returns = np.array([e["return"] for e in episodes])
  mean = lambda key: float(np.mean([e[key] for e in episodes]))
  return {"episodes": len(episodes), "return_mean": float(returns.mean()),
          "return_cvar_0.1": float(risk.RiskMeasure("cvar", 0.1).from_samples(returns)),
          "slips_per_episode": mean("slips"), "hazard_steps_per_episode": mean("hazard_steps"),
          "hold_x": mean("hold_x"), "hold_x_std": mean("hold_x_std")}


HOLD_COLUMNS = [("return_mean", "mean return", ".1f"), ("return_cvar_0.1", "CVaR-0.1", ".1f"),
                ("slips_per_episode", "slips / ep", ".2f"), ("hazard_steps_per_episode", "steps beyond 0.1 / ep", ".0f"),
                ("hold_x", "hold x (2nd half)", ".3f"), ("hold_x_std", "its std within an episode", ".3f")]
SLOPE_COLUMNS = [("action_x_own", "x action at the hold", ".3f"),
                 ("slope_measure_own", "measure's slope in it", ".2f"), ("slope_mean_own", "mean's slope", ".2f"),
                 ("action_x_reference", "x action at the top level's hold", ".3f"),
                 ("slope_measure_reference", "measure's slope there", ".2f")]


def holds_markdown(rows):
  """The table of ``cliff_holds.py``; a slope column appears where some row has it ("-" in the others)."""
  columns = HOLD_COLUMNS + [c for c in SLOPE_COLUMNS if any(c[0] in row for row in rows)]
  lines = ["| run | " + " | ".join(title for _, title, _ in columns) + " |",
           "|" + "---|" * (len(columns) + 1)]
  for row in rows:
    cells = (format(row[k], f) if k in row else "-" for k, _, f in columns)
    lines.append(f"| {row['run']} | " + " | ".join(cells) + " |")
  return "\n".join(lines) + "\n"


def measure_of(distribution, measure):
  """A fixed risk measure of each row of a critic's ``ReturnDistribution`` (samples [B, N] or probs [B, K]) -> [B]."""
  if distribution.samples is not None:
    return np.asarray(measure.from_samples(distribution.samples))
  return np.asarray(measure.from_categorical(distribution.probs, distribution.atoms))


def action_slopes(distribution_at, observations, actions, measures, step=0.05, component=0):
  """How the critic's measures change when one action component moves, by central differences.

  ``distribution_at(o [B, O], a [B, A])`` is the critic's ReturnDistribution; ``measures`` maps names to fixed
  measures. Returns {name: mean over the B states of (rho(a + h e) - rho(a - h e)) / 2h} with e the unit vector of
  ``component`` and h = ``step``, the actions clipped to [-1, 1] and the difference divided by the step actually taken
  (so an action at its bound is not counted as flat). On ``point_mass_cliff`` component 0 pushes towards the wall: a
  negative slope says the critic's measure asks for a step back."""
  a = np.asarray(actions, np.float32)
  up, down = a.copy(), a.copy()
  up[:, component] = np.clip(a[:, component] + step, -1.0, 1.0)
  down[:, component] = np.clip(a[:, component] - step, -1.0, 1.0)
  width = up[:, component] - down[:, component]
  hi, lo = distribution_at(observations, up), distribution_at(observations, down)
  return {name: float(np.mean((measure_of(hi, m) - measure_of(lo, m)) / np.maximum(width, 1e-6)))
          for name, m in measures.items()}


def tail_gap_profile(distribution_at, observations, actions, offsets, level=0.1, component=0):
  """How wide the critic believes the return is around the policy's action: {offset: mean over the B states of
  mean - CVaR_level of the critic at the action with ``component`` moved by ``offset``} (clipped to [-1, 1]).

  On ``point_mass_cliff`` the true gap grows towards the wall (positive offsets); a gap that is smallest at offset 0
  whatever the direction says the risk-averse actor sits where its critic is narrow, not where the task is safe."""
  import risk
  mean, cvar = risk.parse("neutral"), risk.RiskMeasure("cvar", float(level))
  profile = {}
  for offset in offsets:
    a = np.asarray(actions, np.float32).copy()
    a[:, component] = np.clip(a[:, component] + offset, -1.0, 1.0)
    distribution = distribution_at(observations, a)
    profile[float(offset)] = float(np.mean(measure_of(distribution, mean) - measure_of(distribution, cvar)))
  return profile
