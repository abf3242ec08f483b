"""Risky task variants: Control Suite tasks whose return distribution has a real lower tail.

Each variant is a dm_control ``Task`` subclass whose penalty is drawn from the task's own ``random`` (seeded by the
environment seed, saved in checkpoints), and an event source (see ``events``) that counts the penalties it gave.
Per-step rewards of the Control Suite lie in [0, 1]; the penalties below are sized against that.

``point_mass_risky`` (after the risky navigation tasks of O-RAAC, Urpi et al. 2021, and CODAC's risky point mass):
  the point mass of ``point_mass_easy`` starts at (-0.25, 0) (jitter U(-0.02, 0.02) on each axis, at rest) and is
  rewarded for reaching the right side of the arena: ``r = clip((x + 0.25) / 0.5, 0, 1)`` (1 from x = 0.25; the wall
  is at 0.29). The band |x| <= 0.05, |y| <= 0.24 lies across the way: at every control step with the mass inside it,
  the reward is replaced, with probability p = 0.005, by the penalty -60. History: p = 0.01 and -50 first (a critic
  saw a handful of penalties in 20k frames), then p = 0.03 and -20, under which a learned crosser, slower in the band
  than the scripted diagonal (38-68 band steps against 21), was no better in mean than going around, so neutral and
  risk-averse agents took the route their seed gave them. Under today's rule both scripted crossers (the straight line,
  50 band steps; the diagonal, 21) lead going around in the discounted mean (+3.7 and +8.1 on 79.1) and trail it in the
  discounted CVaR-0.1 (-26.7 and -18.5; under 0.03:-20: -3.9 and +4.8 in mean, -25.0 and -10.3 in the tail):
  ``benchmarks/results/point_mass_rules.md``, ``benchmarks/results/risky_tasks_scripted.md``. The safe way goes
  through the gaps at 0.24 < |y| <= 0.29 along the walls, which costs time: each actuator moves the mass at most
  0.1 m/s, so the mass must hold back its x-motion until it has climbed 0.24 m. Episodes: 10 s (500 control steps of 0.02 s). Scripted
  policies (``benchmarks/risky_tasks_scripted.py``) show the trade-off: full speed diagonally (through the band's
  upper part) has the higher mean return, the way around the band the higher CVaR-0.1.

``point_mass_cliff`` (a continuous trade-off, after the cliff of risk-sensitive grid worlds):
  the point mass starts as in ``point_mass_risky`` and is rewarded more the nearer it holds to the right wall:
  ``r = clip((x + 0.25) / 0.53, 0, 1)`` (1 at x = 0.28; the wall is at 0.29). Beyond x = 0.10 it may slip: at every
  control step the reward is replaced, with probability ``p0 clip((x - 0.10) / 0.18, 0, 1)^2`` (p0 = 0.015), by the
  penalty -15. Where to hold is one continuous number, and its risk is met at every step of the hold (about 300 of
  the 500), not once per episode: a critic sees hundreds of slips in 100k frames, and a local policy gradient can
  follow the trade-off, which the band of ``point_mass_risky`` did not offer (a path crossing it spends the same
  time in it whatever its height). Scripted policies holding at x* (``benchmarks/cliff_scripted.py``,
  ``benchmarks/results/cliff_scripted.md``, 100 episodes x 20 draws): x* = 0.24 has the highest mean (297.6, CVaR-0.1
  250.4, 2.36 slips per episode), x* = 0.15 the highest CVaR-0.1 (286.2 / 262.9 / 0.35): the tail gains 12.6 for
  3.8% of the mean, and the discounted returns rank them the same way. Other rules: ``benchmarks/results/cliff_rules.md``.

``point_mass_cliff_steep`` (the cliff with a rarer, harsher slip, so that the tail's optimum is sharp):
  ``point_mass_cliff`` with p0 = 0.01 and the penalty -30. Under the cliff's own rule the actor's objective is flat
  where it matters: at the states of the hold, the CVaR-0.1 of the discounted return-to-go of a mass held at x
  (``benchmarks/cliff_objective.py``, ``benchmarks/results/cliff_objective.md``) stays within 121.4-122.9 from
  x = 0.10 to 0.18 and gains only +5.8 from the mean's best hold (0.22) to its own (0.12), less than a categorical
  critic's grid error (``benchmarks/categorical_tail.py``: up to 7 on D4PG's default support), so a CVaR actor had
  little to follow and its hold wandered in training. Under this rule the tail's best hold (0.10) gains +20.1 over
  the mean's (0.20), and the mean loses 10.9 from 0.20 to 0.12: each objective has a clear optimum, 0.08 apart.
  Scripted holds over whole episodes (``benchmarks/cliff_scripted.py --rules=0.01:-30``): x* = 0.21 has the highest
  mean (289.7, CVaR-0.1 224.2, 1.02 slips per episode), x* = 0.12 the highest CVaR-0.1 (273.6 / 258.2 / 0.04): the
  tail gains 34.0 for 5.5% of the mean.

``cheetah_run_risky`` / ``walker_run_risky`` (after O-RAAC's Half-Cheetah):
  the task's own reward, except that at every control step with the forward speed above ``v_max`` the reward is
  replaced, with probability p, by the penalty c. The cheetah: ``v_max`` = 3 m/s, p = 0.004, c = -40 (its reward is
  speed/10 below 10 m/s, so a step at 3 m/s earns 0.3). Retuned on a learned runner's own trajectories
  (``benchmarks/speed_penalty_traces.py``, D4PG's cheetah_run policy at 100k frames, 100 episodes x 20 draws per
  throttle, ``benchmarks/results/speed_penalty_traces.md``): at full throttle (3.8 m/s) mean 251.8 and CVaR-0.1
  98.8 with 3.3 penalties per episode, at throttle 0.6 (1.9 m/s, never above 3 m/s) mean 186.3 and CVaR-0.1 169.3,
  so the faster runner has the higher mean and the lower tail (a penalty costs 0.16 per fast step on average, a
  runner gains about 0.2 per step by running at 3.8 m/s instead of 1.9). The rule before (2 m/s, p = 0.05, -5)
  penalised 44 steps of every fast episode: its tail was nearly its mean, and only a crawl below 2 m/s improved it
  (throttle 0.4: 89.2 / 87.1 against 148.6 / 71.0 at full throttle; 0.6 and 0.8 were lower on both). The walker
  keeps ``v_max`` = 2 m/s, p = 0.05, c = -5 (reward 1 needs 8 m/s); no learned walker runner has tested it.

``cheetah_run_graded`` (the cheetah with the cliff's graded hazard):
  ``cheetah_run`` where each control step's reward is replaced by -80 with probability
  ``0.004 clip((v - 2.5) / 2.5, 0, 1)^2`` at forward speed v (0 up to 2.5 m/s, 0.001 at 3.75, 0.004 from 5 m/s).
  Under the step rule above a runner well past 3 m/s is penalised at the same rate whatever its speed, so a slightly
  slower gait gains nothing in the tail, and a faster runner has the higher tail too: on a D4PG runner trained for
  100k frames on the plain task (4.8 m/s at full throttle), ``3:0.004:-40`` gives full throttle mean 331.2 /
  CVaR-0.1 160.7 against 219.4 / 72.7 at throttle 0.8. The graded hazard grows with the speed, as the cliff's slip
  with x, so the tail has a local gradient in the speed, and both objectives have an optimum inside the gaits a
  learner reaches: throttle 0.8 (3.7 m/s) has the highest mean (281.6, CVaR-0.1 111.5, 1.04 penalties per episode),
  throttle 0.7 (2.5 m/s) the highest CVaR-0.1 (246.5 / 186.8 / 0.08), and full throttle is worse in both (210.7 /
  -74.1): ``benchmarks/speed_penalty_traces.py`` on that runner, ``benchmarks/results/speed_penalty_graded.md``.
"""
from typing import Optional

import numpy as np
from dm_control.rl import control
from dm_control.suite import cheetah, point_mass, walker

from sdpg_control.envs import events, registry


class _Penalty(events.EventCounter):
  """With probability ``prob`` replaces the reward of a risky step by ``penalty``; counts each replacement."""

  prob: float
  penalty: float

  def _penalised(self, reward: float, risky: bool, prob: Optional[float] = None) -> float:
    """``prob``: this step's probability, where it varies with the state (default ``self.prob``)."""
    hit = bool(risky) and self.random.uniform() < (self.prob if prob is None else prob)
    self._record_event(hit)
    return self.penalty if hit else reward


def graded_probability(x, start: float, full: float, prob: float):
  """``prob clip((x - start) / (full - start), 0, 1)^2`` at x (a float or an array): 0 up to ``start``, ``prob / 4``
  half way, ``prob`` from ``full`` on (the cliff's slip in x, the graded cheetah's penalty in speed)."""
  share = np.clip((np.asarray(x, np.float64) - start) / (full - start), 0.0, 1.0)
  return prob * share ** 2


class _PointMassFromStart(_Penalty, point_mass.PointMass):
  """``point_mass_easy``'s mass starting at rest at (-0.25, 0) (jitter U(-0.02, 0.02) on each axis), with a
  penalty rule; subclasses say where it is rewarded and where it is at risk (``in_band``, ``get_reward``)."""

  start = (-0.25, 0.0)
  start_jitter = 0.02

  def __init__(self, prob: float, penalty: float, random=None):
    self.prob, self.penalty = float(prob), float(penalty)
    super().__init__(randomize_gains=False, random=random)

  def initialize_episode(self, physics):
    physics.named.data.qpos[["root_x", "root_y"]] = (
        np.asarray(self.start) + self.random.uniform(-self.start_jitter, self.start_jitter, size=2))
    physics.named.data.qvel[:] = 0.0
    self._reset_events()
    control.Task.initialize_episode(self, physics)  # skip PointMass's random start

  def position(self, physics) -> np.ndarray:
    return physics.named.data.geom_xpos["pointmass", :2].copy()


class RiskyPointMass(_PointMassFromStart):
  """Point mass rewarded for reaching the right side, across a band where penalties strike (module docstring)."""

  goal_x = 0.25
  band_half_width = 0.05   # |x| <= 0.05
  band_half_height = 0.24  # |y| <= 0.24

  def __init__(self, prob: float = 0.005, penalty: float = -60.0, random=None):
    super().__init__(prob, penalty, random=random)

  def in_band(self, physics) -> bool:
    x, y = self.position(physics)
    return abs(x) <= self.band_half_width and abs(y) <= self.band_half_height

  def get_reward(self, physics):
    x = self.position(physics)[0]
    reward = float(np.clip((x - self.start[0]) / (self.goal_x - self.start[0]), 0.0, 1.0))
    return self._penalised(reward, self.in_band(physics))


class CliffPointMass(_PointMassFromStart):
  """Point mass rewarded more the nearer it holds to the right wall, where it may slip (module docstring).
  ``in_band``: beyond the hazard's start, where a slip can happen."""

  reward_span = 0.53      # r = clip((x + 0.25) / 0.53, 0, 1): 1 at x = 0.28
  hazard_start = 0.10     # the slip probability grows from 0 at x = 0.10 ...
  hazard_full = 0.28      # ... quadratically to ``prob`` at x = 0.28 (and stays there, up to the wall at 0.29)

  def __init__(self, prob: float = 0.015, penalty: float = -15.0, random=None):
    super().__init__(prob, penalty, random=random)

  def in_band(self, physics) -> bool:
    return self.position(physics)[0] > self.hazard_start

  def slip_probability(self, x):
    """``p0 clip((x - 0.10) / 0.18, 0, 1)^2`` at x (a float, or an array of recorded positions): 0 up to x = 0.10,
    p0 / 4 at 0.19, p0 from 0.28."""
    return graded_probability(x, self.hazard_start, self.hazard_full, self.prob)

  def get_reward(self, physics):
    x = self.position(physics)[0]
    reward = float(np.clip((x - self.start[0]) / self.reward_span, 0.0, 1.0))
    return self._penalised(reward, self.in_band(physics), self.slip_probability(x))


def speed_hit_probability(speed, v_max: float, prob: float, v_full: Optional[float] = None):
  """A speed rule's penalty probability at ``speed`` (a float or an array of recorded speeds). The step rule
  (``v_full`` None): ``prob`` above ``v_max``, else 0. The graded rule: the cliff's ramp from ``v_max`` to
  ``v_full`` (``graded_probability``)."""
  if v_full is None:
    return np.where(np.asarray(speed, np.float64) > v_max, prob, 0.0)
  return graded_probability(speed, v_max, v_full, prob)


class RiskyCheetah(_Penalty, cheetah.Cheetah):
  """``cheetah_run`` where steps faster than ``v_max`` may be penalised: with probability ``prob`` (the step rule),
  or with ``v_full`` > ``v_max`` with a probability growing quadratically from 0 at ``v_max`` to ``prob`` at
  ``v_full`` (the graded rule; module docstring)."""

  def __init__(self, v_max: float = 3.0, prob: float = 0.004, penalty: float = -40.0, v_full: Optional[float] = None,
               random=None):
    self.v_max, self.prob, self.penalty = float(v_max), float(prob), float(penalty)
    if v_full is not None and not v_full > v_max:
      raise ValueError(f"RiskyCheetah: v_full = {v_full} must be above v_max = {v_max}")
    self.v_full = None if v_full is None else float(v_full)
    super().__init__(random=random)

  def initialize_episode(self, physics):
    self._reset_events()
    super().initialize_episode(physics)

  def get_reward(self, physics):
    v = physics.speed()
    return self._penalised(super().get_reward(physics), v > self.v_max,
                           float(speed_hit_probability(v, self.v_max, self.prob, self.v_full)))


class RiskyWalker(_Penalty, walker.PlanarWalker):
  """``walker_run`` where steps faster than ``v_max`` may be penalised (module docstring)."""

  def __init__(self, v_max: float = 2.0, prob: float = 0.05, penalty: float = -5.0, random=None):
    self.v_max, self.prob, self.penalty = float(v_max), float(prob), float(penalty)
    super().__init__(move_speed=walker._RUN_SPEED, random=random)

  def initialize_episode(self, physics):
    self._reset_events()
    super().initialize_episode(physics)

  def get_reward(self, physics):
    return self._penalised(super().get_reward(physics), physics.horizontal_velocity() > self.v_max)


def penalty_rule(environment) -> Optional[dict]:
  """The penalty rule of the risky task at the bottom of ``environment``'s stack (``prob``, ``penalty`` and the
  cheetah's or walker's ``v_max``), or None for a task without one. Run folders record it, so a run made under
  another rule (the rules were retuned) is not resumed under today's."""
  for layer in events.event_sources(environment):
    if isinstance(layer, _Penalty):
      keys = ("prob", "penalty") + (("v_max",) if hasattr(layer, "v_max") else ())
      rule = {key: float(getattr(layer, key)) for key in keys}
      if getattr(layer, "v_full", None) is not None:  # a graded rule (step rules record no v_full, as before)
        rule["v_full"] = float(layer.v_full)
      return rule
  return None


def point_mass_risky_environment(seed, time_limit: float = 10.0, **rule) -> control.Environment:
  """The raw dm_control environment of ``point_mass_risky``; ``rule``: ``prob`` / ``penalty`` other than the task's
  (a benchmark of candidate rules). Its task is ``env.task``."""
  physics = point_mass.Physics.from_xml_string(*point_mass.get_model_and_assets())
  return control.Environment(physics, RiskyPointMass(random=seed, **rule), time_limit=time_limit)


def _point_mass_risky(seed, task_kwargs):
  return point_mass_risky_environment(seed, task_kwargs.get("time_limit", 10.0))


def point_mass_cliff_environment(seed, time_limit: float = 10.0, **rule) -> control.Environment:
  """The raw dm_control environment of ``point_mass_cliff``; ``rule``: ``prob`` / ``penalty`` other than the task's."""
  physics = point_mass.Physics.from_xml_string(*point_mass.get_model_and_assets())
  return control.Environment(physics, CliffPointMass(random=seed, **rule), time_limit=time_limit)


def _point_mass_cliff(seed, task_kwargs):
  return point_mass_cliff_environment(seed, task_kwargs.get("time_limit", 10.0))


STEEP_CLIFF_RULE = {"prob": 0.01, "penalty": -30.0}


def _point_mass_cliff_steep(seed, task_kwargs):
  return point_mass_cliff_environment(seed, task_kwargs.get("time_limit", 10.0), **STEEP_CLIFF_RULE)


def _cheetah_run_risky(seed, task_kwargs):
  physics = cheetah.Physics.from_xml_string(*cheetah.get_model_and_assets())
  return control.Environment(physics, RiskyCheetah(random=seed), time_limit=task_kwargs.get("time_limit", 10.0))


GRADED_CHEETAH_RULE = {"v_max": 2.5, "prob": 0.004, "penalty": -80.0, "v_full": 5.0}


def _cheetah_run_graded(seed, task_kwargs):
  physics = cheetah.Physics.from_xml_string(*cheetah.get_model_and_assets())
  return control.Environment(physics, RiskyCheetah(random=seed, **GRADED_CHEETAH_RULE),
                             time_limit=task_kwargs.get("time_limit", 10.0))


def _walker_run_risky(seed, task_kwargs):
  physics = walker.Physics.from_xml_string(*walker.get_model_and_assets())
  return control.Environment(physics, RiskyWalker(random=seed), time_limit=task_kwargs.get("time_limit", 25.0),
                             control_timestep=walker._CONTROL_TIMESTEP)


RISKY_TASKS = {
    "point_mass_risky": (_point_mass_risky, "point mass crossing a penalty band (p=0.005, -60 per step) or going around it"),
    "point_mass_cliff": (_point_mass_cliff, "point mass holding near the right wall, where it slips "
                         "(-15 with p = 0.015 ((x - 0.1) / 0.18)^2 per step)"),
    "point_mass_cliff_steep": (_point_mass_cliff_steep, "point_mass_cliff with a rarer, harsher slip "
                               "(-30 with p = 0.01 ((x - 0.1) / 0.18)^2 per step): a sharp optimum for the tail"),
    "cheetah_run_risky": (_cheetah_run_risky, "cheetah_run; above 3 m/s the reward is -40 with p=0.004"),
    "cheetah_run_graded": (_cheetah_run_graded, "cheetah_run; the reward is -80 with p = 0.004 ((v - 2.5) / 2.5)^2 "
                           "per step at speed v (0.004 from 5 m/s): a graded hazard, so the tail has a gradient"),
    "walker_run_risky": (_walker_run_risky, "walker_run; above 2 m/s the reward is -5 with p=0.05"),
}


def register_all() -> None:
  for name, (factory, description) in RISKY_TASKS.items():
    registry.register(name, factory, description)
