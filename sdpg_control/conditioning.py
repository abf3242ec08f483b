"""An actor (and critic) conditioned on the risk level: pi(a | o, level) for every level of a ``risk.RiskRange``.

The level enters the networks as one more observation component, its *feature* in [-1, 1]: ``2 u - 1`` with ``u`` the
level's place on the range, ``(level - low) / (high - low)`` (``feature_scale="linear"``, the default) or
``log(level / low) / log(high / low)`` (``"log"``, for a range above 0: cvar 0.1 and 0.25 lie 0.16 apart on
cvar:0.05..1 linearly, 0.61 apart on the log scale). :func:`encoded` attaches the scale to the range
(:class:`EncodedRange`), so every function below reads it from the measure it is given:

- acting: :class:`LevelObservation` appends the feature to every observation of an environment; a training
  environment draws a new level from the range at every reset, an evaluation one holds a fixed level;
- learning: :func:`relabel` gives every transition of a replay batch a fresh level (the same for ``o_tm1`` and
  ``o_t``): the level changes what the policy does, never the dynamics, so a transition is valid data
  at every level, and the critic, which sees the level too, learns the return distribution of the policy at that
  level;
- deployment: :func:`level_policy` turns an agent's policy into ``policy_at(params, key, observation, level)``;
- the losses read a transition's level back from its observation (:func:`level_of`) and score the critic's return
  distribution with that level's measure (:func:`risk_of_samples`, :func:`risk_of_categorical`).

Levels are drawn by :func:`draw_levels`: uniformly on the range, or log-uniformly (``sampling="log"``: as much mass
on [0.05, 0.1] as on [0.5, 1], where the uniform puts a tenth as much on the risk-averse end); ``auto`` (the
default of launch/run.py) takes log-uniform for a range above 0. On point_mass_cliff the uniform draw left D4PG's
conditioned actor as bold at level 0.1 as at 1, the log-uniform one made it level-aware (README, issue 17).

A fixed risk measure (``risk.RiskMeasure``) passes through every function here unchanged, so an agent's code has one
path for both.
"""
import dataclasses
from typing import Optional, Sequence

import dm_env
import jax.numpy as jnp
import numpy as np
from dm_env import specs

from risk import RiskMeasure, RiskRange
from sdpg_control import types
from sdpg_control.envs import wrappers


def evaluation_levels(trained, extra, risk_levels: Sequence[str] = ()):
  """What ``launch/evaluate.py`` evaluates a run trained with ``trained`` (a RiskMeasure or a RiskRange) at:
  ``(level, extra, levels)``: the conditioned actor's level (the range's upper end unless ``extra``, a parsed
  ``--risk``, names a level of the range; None for a fixed-level run), the extra measure to report (None when it
  became the level) and the ``--risk_levels`` values as floats. ValueError names a level outside the trained range,
  another measure than the range's, a non-number, or levels for a run without a range."""
  level, levels = None, []
  conditioned = is_conditioned(trained)
  if conditioned:
    level = trained.high
    if extra is not None:
      if not isinstance(extra, RiskMeasure) or extra.name != trained.name:
        raise ValueError(f"--risk={extra}: this actor was trained on the range {trained}; give a level of it, e.g. "
                         f"--risk={trained.name}{trained.low!r}")
      if not trained.contains(extra.param):
        raise ValueError(f"--risk={extra}: level {extra.param!r} is outside the trained range {trained} "
                         f"({trained.low!r} to {trained.high!r})")
      level, extra = extra.param, None
  if risk_levels:
    if not conditioned:
      raise ValueError(f"--risk_levels needs a run trained with a risk range (e.g. --risk=cvar:0.05..1); this run "
                       f"has --risk={trained}")
    for text in risk_levels:
      try:
        value = float(text)
      except ValueError:
        raise ValueError(f"--risk_levels: {text!r} is not a number") from None
      if not trained.contains(value):
        raise ValueError(f"--risk_levels: level {value!r} is outside the trained range {trained} "
                         f"({trained.low!r} to {trained.high!r})")
      levels.append(value)
  return level, extra, levels


def is_conditioned(measure) -> bool:
  return isinstance(measure, RiskRange)


FEATURE_SCALES = ("linear", "log")


@dataclasses.dataclass(frozen=True)
class EncodedRange(RiskRange):
  """A :class:`risk.RiskRange` with the scale its level is fed to the networks on (``feature_scale``: linear or log).

  It prints as its range (``str``: ``cvar:0.05..1``), so a run's saved ``risk`` is the user's spec and the scale is
  saved beside it (``ExperimentConfig.level_feature``)."""
  feature_scale: str = "linear"

  def __post_init__(self):
    super().__post_init__()
    check_feature_scale(self, self.feature_scale)


def check_feature_scale(measure: RiskRange, scale: str) -> None:
  """ValueError naming the problem if ``measure``'s levels cannot be fed on ``scale``."""
  if scale not in FEATURE_SCALES:
    raise ValueError(f"level feature {scale!r} is not one of {', '.join(FEATURE_SCALES)}")
  if scale == "log" and measure.low <= 0.0:
    raise ValueError(f"level feature 'log' needs a range above 0; {measure} starts at {measure.low!r}")


def encoded(measure, scale: str = "linear"):
  """A range with its level fed on ``scale`` (an :class:`EncodedRange`); a fixed measure as it is."""
  if not is_conditioned(measure):
    return measure
  return EncodedRange(measure.name, measure.low, measure.high, scale)


def feature_scale(measure: RiskRange) -> str:
  return getattr(measure, "feature_scale", "linear")


def feature(measure: RiskRange, level):
  """The level's network input in [-1, 1] (numpy arrays or floats, in their own precision): ``2 u - 1``, ``u`` the
  level's place on the range on the measure's scale (module docstring)."""
  if feature_scale(measure) == "log":
    return 2.0 * np.log(level / measure.low) / float(np.log(measure.high / measure.low)) - 1.0
  return 2.0 * (level - measure.low) / (measure.high - measure.low) - 1.0


def level_of(measure: RiskRange, observation):
  """The level of observations [..., O + 1] whose last component is its feature -> [...] (jnp inside a jitted loss).
  On the log scale the level is clipped to the range (exp's rounding can leave 1 + 1e-7 at the top)."""
  u = (observation[..., -1] + 1.0) * 0.5
  if feature_scale(measure) == "log":
    level = measure.low * jnp.exp(u * float(np.log(measure.high / measure.low)))
    return jnp.clip(level, measure.low, measure.high)
  return measure.low + u * (measure.high - measure.low)


def risk_of_samples(measure, z, observation):
  """The risk measure of samples z [B, N]: a fixed measure's, or each row's own level's for a range -> [B]."""
  if is_conditioned(measure):
    return measure.from_samples(z, level_of(measure, observation))
  return measure.from_samples(z)


def sampled_levels_of(measure, tau, observation):
  """IQN's distorted levels of uniform levels tau [B, N]: a fixed measure's, or each row's own level's -> [B, N]."""
  if is_conditioned(measure):
    return measure.sampled_levels(tau, level_of(measure, observation))
  return measure.sampled_levels(tau)


def risk_of_categorical(measure, probs, atoms, observation):
  """The risk measure of probs [..., K] on atoms [K] at observation [..., O(+1)] -> [...]."""
  if is_conditioned(measure):
    return measure.from_categorical(probs, atoms, level_of(measure, observation))
  return measure.from_categorical(probs, atoms)


def level_policy(policy, measure: RiskRange):
  """A conditioned actor's ``policy(params, key, observation [..., O + 1])`` (an agent builder's ``make_policy``)
  -> ``policy_at(params, key, observation [..., O], level)``: the level as an argument, a float or an array [...]
  (one per observation), fed on the measure's scale as :class:`LevelObservation` feeds it. A level outside the
  range is ``RiskRange.measure``'s ValueError, naming the range."""
  def policy_at(params, key, observation, level):
    observation = np.asarray(observation, np.float32)
    level = np.broadcast_to(np.asarray(level, np.float64), observation.shape[:-1])
    outside = level[(level < measure.low) | (level > measure.high)]
    if outside.size:
      measure.measure(float(outside.flat[0]))  # raises, naming the range
    f = np.asarray(feature(measure, level), np.float32)[..., None]
    return policy(params, key, np.concatenate([observation, f], axis=-1))
  return policy_at


SAMPLINGS = ("auto", "uniform", "log")


def resolve_sampling(measure, sampling: str) -> str:
  """``auto`` -> ``log`` for a range above 0 (cvar:0.05..1), ``uniform`` otherwise; the others as they are."""
  if sampling == "auto":
    return "log" if is_conditioned(measure) and measure.low > 0.0 else "uniform"
  return sampling


def check_sampling(measure: RiskRange, sampling: str) -> None:
  """ValueError naming the problem if ``sampling`` cannot draw the levels of ``measure``."""
  if sampling not in SAMPLINGS:
    raise ValueError(f"level sampling {sampling!r} is not one of {', '.join(SAMPLINGS)}")
  sampling = resolve_sampling(measure, sampling)
  if sampling == "log" and measure.low <= 0.0:
    raise ValueError(f"level sampling 'log' needs a range above 0; {measure} starts at {measure.low!r}")


def draw_levels(measure: RiskRange, rng, size=None, sampling: str = "uniform"):
  """Levels of the range from ``rng`` (a numpy Generator or RandomState): uniform on [low, high], or with
  ``sampling="log"`` exp(uniform(log low, log high)) (density 1 / (level log(high / low))); ``auto``: see
  :func:`resolve_sampling`."""
  check_sampling(measure, sampling)
  sampling = resolve_sampling(measure, sampling)
  if sampling == "log":
    return np.exp(rng.uniform(np.log(measure.low), np.log(measure.high), size=size))
  return rng.uniform(measure.low, measure.high, size=size)


def relabel(batch: types.Transition, measure: RiskRange, rng: np.random.Generator,
            sampling: str = "uniform") -> types.Transition:
  """The batch [B] with a fresh level per transition (:func:`draw_levels`) in both observations."""
  levels = np.asarray(draw_levels(measure, rng, batch.reward.shape, sampling), np.float32)
  f = feature(measure, levels)[..., None]
  o = np.concatenate([batch.observation[..., :-1], f], axis=-1)
  o_t = np.concatenate([batch.next_observation[..., :-1], f], axis=-1)
  return batch._replace(observation=o, next_observation=o_t)


class LevelObservation(wrappers.Wrapper):
  """Appends the risk level's feature to every observation [O] -> [O + 1].

  With ``level=None`` (training) a new level is drawn from the range at every reset (:func:`draw_levels` with
  ``sampling``), from the wrapper's own seeded ``random`` (saved and restored with checkpoints, as the perturbations'
  are); with a level, that level.
  """

  def __init__(self, environment: dm_env.Environment, measure: RiskRange, seed: int = 0,
               level: Optional[float] = None, sampling: str = "uniform"):
    super().__init__(environment)
    if level is not None:
      measure.measure(level)  # a level outside the range raises, naming the range
    check_sampling(measure, sampling)
    self._measure, self._fixed, self._sampling = measure, level, sampling
    self.random = np.random.RandomState(seed)
    self.level = level
    inner = environment.observation_spec()
    self._spec = specs.Array((inner.shape[0] + 1,), np.float32, name="observation")

  def _append(self, timestep: dm_env.TimeStep) -> dm_env.TimeStep:
    f = np.float32(feature(self._measure, self.level))
    return timestep._replace(observation=np.append(timestep.observation, f).astype(np.float32))

  def reset(self):
    self.level = self._fixed if self._fixed is not None else float(
        draw_levels(self._measure, self.random, sampling=self._sampling))
    return self._append(self._environment.reset())

  def step(self, action):
    return self._append(self._environment.step(action))

  def observation_spec(self):
    return self._spec
