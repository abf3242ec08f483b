"""The numbers of ``benchmarks/risky_paths.py`` and ``benchmarks/cliff_holds.py`` (kept free of flags so that tests
load it): one point-mass episode's path through or around ``point_mass_risky``'s penalty band, or where it holds on
``point_mass_cliff``, and a run's summary over episodes."""
import numpy as np


def rollout(env, policy, params, repeat):
  """One episode: positions [T, 2] and rewards [T] of every control step, and whether each step was in the band."""
  import jax
  task, key = env.task, jax.random.PRNGKey(0)
  timestep, positions, rewards, band = env.reset(), [], [], []
  while not timestep.last():
    action = np.asarray(policy(params, key, timestep.observation))
    for _ in range(repeat):
      timestep = env.step(action)
      positions.append(task.position(env.physics))
      rewards.append(float(timestep.reward))
      band.append(task.in_band(env.physics))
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


def holds_markdown(rows):
  lines = ["| run | " + " | ".join(title for _, title, _ in HOLD_COLUMNS) + " |", "|" + "---|" * (len(HOLD_COLUMNS) + 1)]
  for row in rows:
    lines.append(f"| {row['run']} | " + " | ".join(format(row[k], f) for k, _, f in HOLD_COLUMNS) + " |")
  return "\n".join(lines) + "\n"
