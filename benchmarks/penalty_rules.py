"""Speed-penalty rules applied to recorded trajectories (flag-free, so tests can import it).

The rule of ``cheetah_run_risky`` / ``walker_run_risky`` (``sdpg_control.envs.risky``): at every control step whose
forward speed is above ``v_max`` the step's reward is replaced by ``c`` with probability ``p`` (``v_max:p:c``); the
graded rule (``v_max..v_full:p:c``) replaces it with probability ``p clip((v - v_max) / (v_full - v_max), 0, 1)^2``. The draw does not
change the dynamics and the policy never observes it, so a task's return distribution under a rule can be read off
the plain task's trajectories: draw the penalties on the recorded speeds and rewards.
"""
from typing import NamedTuple, Optional

import numpy as np

from sdpg_control.envs.risky import speed_hit_probability


class Rule(NamedTuple):
  v_max: float
  p: float
  c: float
  v_full: Optional[float] = None   # None: the step rule; a speed above v_max: the graded rule

  def __str__(self):
    speeds = f"{self.v_max:g}" if self.v_full is None else f"{self.v_max:g}..{self.v_full:g}"
    return f"{speeds}:{self.p:g}:{self.c:g}"

  def probability(self, speed) -> np.ndarray:
    """The penalty probability at each recorded speed (the risky task's own ``speed_hit_probability``)."""
    return speed_hit_probability(speed, self.v_max, self.p, self.v_full)


def forward_speed(physics) -> float:
  """The speed the risky rules test: the cheetah's ``speed()``, the walker's ``horizontal_velocity()``."""
  return float(physics.speed() if hasattr(physics, "speed") else physics.horizontal_velocity())


def parse_rule(text: str) -> Rule:
  """``"v_max:p:c"`` (the step rule, e.g. ``2:0.05:-5``) or ``"v_max..v_full:p:c"`` (the graded rule, e.g.
  ``2..6:0.01:-60``) as a Rule; ValueError naming the text and the form otherwise."""
  form = "v_max:p:c or v_max..v_full:p:c (numbers, e.g. 2:0.05:-5 or 2..6:0.01:-60)"
  parts = text.split(":")
  try:
    if len(parts) != 3:
      raise ValueError
    speeds = [float(x) for x in parts[0].split("..")]
    if len(speeds) > 2:
      raise ValueError
    p, c = float(parts[1]), float(parts[2])
  except ValueError:
    raise ValueError(f"penalty rule {text!r} is not {form}") from None
  _check_probability(text, p)
  v_full = speeds[1] if len(speeds) == 2 else None
  if v_full is not None and not v_full > speeds[0]:
    raise ValueError(f"penalty rule {text!r}: v_full = {v_full:g} must be above v_max = {speeds[0]:g}")
  return Rule(speeds[0], p, c, v_full)


def parse_band_rule(text: str) -> tuple[float, float]:
  """``"p:c"`` (e.g. ``0.01:-50``, a rule of ``point_mass_risky``'s band) as (p, c); ValueError naming the text."""
  try:
    p, c = (float(x) for x in text.split(":"))
  except ValueError:
    raise ValueError(f"penalty rule {text!r} is not p:c (two numbers, e.g. 0.01:-100)") from None
  _check_probability(text, p)
  return p, c


def _check_probability(text: str, p: float):
  if not 0.0 <= p <= 1.0:
    raise ValueError(f"penalty rule {text!r}: p = {p:g} is not a probability in [0, 1]")


def penalised_returns(speed: np.ndarray, reward: np.ndarray, rule: Rule, discount: float,
                      rng: np.random.Generator, draws: int = 1):
  """Returns under ``rule`` of recorded episodes.

  Args:
    speed, reward: [E, T] forward speed and the plain task's reward at each control step.
    discount: per control step.
    draws: penalty draws per recorded episode (each a sample of the risky task's return for that trajectory).
  Returns:
    episode returns, discounted returns ``sum_t discount**t r_t`` and penalties, each [E * draws] (episode-major).
  """
  speed, reward = np.asarray(speed, float), np.asarray(reward, float)
  if speed.shape != reward.shape or speed.ndim != 2:
    raise ValueError(f"speed {speed.shape} and reward {reward.shape} must both be [episodes, steps]")
  return hazard_penalised_returns(rule.probability(speed), reward, rule.c, discount, rng, draws)


def masked_penalised_returns(risky: np.ndarray, reward: np.ndarray, p: float, c: float, discount: float,
                             rng: np.random.Generator, draws: int = 1):
  """Returns of recorded episodes when each step with ``risky`` [E, T] true has its reward [E, T] replaced by ``c``
  with probability ``p`` (any penalty rule of ``sdpg_control.envs.risky``: a speed above a limit, the point mass's
  band). The same outputs as :func:`penalised_returns`."""
  risky, reward = np.asarray(risky, bool), np.asarray(reward, float)
  if risky.shape != reward.shape or risky.ndim != 2:
    raise ValueError(f"risky {risky.shape} and reward {reward.shape} must both be [episodes, steps]")
  return hazard_penalised_returns(np.where(risky, p, 0.0), reward, c, discount, rng, draws)


def hazard_penalised_returns(prob: np.ndarray, reward: np.ndarray, c: float, discount: float,
                             rng: np.random.Generator, draws: int = 1):
  """Returns of recorded episodes when each step's reward [E, T] is replaced by ``c`` with that step's own
  probability ``prob`` [E, T] (a rule whose probability varies with the state: ``point_mass_cliff``'s slip). The
  same outputs as :func:`penalised_returns`."""
  prob, reward = np.asarray(prob, float), np.asarray(reward, float)
  if prob.shape != reward.shape or prob.ndim != 2:
    raise ValueError(f"prob {prob.shape} and reward {reward.shape} must both be [episodes, steps]")
  prob = np.repeat(prob, draws, axis=0)                               # [E * draws, T]
  r = np.repeat(reward, draws, axis=0)
  hits = rng.random(prob.shape) < prob
  r = np.where(hits, c, r)
  return r.sum(1), r @ (discount ** np.arange(r.shape[1])), hits.sum(1)
