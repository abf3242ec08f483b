"""The spec language (``"cvar0.1"``) and :class:`RiskMeasure`, the object an agent's actor loss holds."""
import dataclasses
import functools
import math
import re
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp

from risk import distortions, measures


class _Kind(NamedTuple):
  param: Optional[str]                      # the parameter's name, None for "neutral"
  check: Callable[[float], bool]            # is the value allowed?
  allowed: str                              # the allowed range, in words
  averse: Callable[[float], bool]           # is this setting risk-averse?
  distortion: Optional[Callable] = None     # g(u, param) for the distorted expectations
  summary: str = ""
  levels: Optional[Callable] = None         # IQN's beta(tau, param) = g^{-1}: the level a sampled tau reads


_KINDS = {
    "neutral": _Kind(None, lambda _: True, "no number", lambda _: False, lambda u, _: u, "the mean",
                     lambda tau, _: tau),
    "cvar": _Kind("alpha", lambda a: 0.0 < a <= 1.0, "0 < alpha <= 1", lambda a: a < 1.0, distortions.cvar,
                  "mean of the lowest alpha fraction", distortions.cvar_levels),
    "var": _Kind("alpha", lambda a: 0.0 < a < 1.0, "0 < alpha < 1", lambda a: True, distortions.var,
                 "the lower alpha-quantile", distortions.var_levels),
    "wang": _Kind("eta", lambda e: True, "any real eta (< 0 risk-averse)", lambda e: e < 0, distortions.wang,
                  "Wang distortion", distortions.wang_levels),
    "pow": _Kind("eta", lambda e: True, "any real eta (< 0 risk-averse)", lambda e: e < 0, distortions.pow_,
                 "power distortion", distortions.pow_levels),
    "cpw": _Kind("eta", lambda e: 0.28 <= e <= 1.0, "0.28 <= eta <= 1 (0.71 usual)", lambda e: False,
                 distortions.cpw, "cumulative probability weighting", distortions.cpw_weighting),
    "meanstd": _Kind("lambda", lambda l: l >= 0.0, "lambda >= 0", lambda l: l > 0, None, "mean - lambda * std"),
    "meanvar": _Kind("lambda", lambda l: l >= 0.0, "lambda >= 0", lambda l: l > 0, None, "mean - lambda * variance"),
    "semidev": _Kind("lambda", lambda l: l >= 0.0, "lambda >= 0", lambda l: l > 0, None,
                     "mean - lambda * downside semi-deviation"),
    "entropic": _Kind("beta", lambda b: b > 0.0, "beta > 0", lambda b: True, None, "-(1/beta) log E exp(-beta Z)"),
}

_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_SPEC = re.compile(r"([a-z]+)(.*)", re.DOTALL)


def allowed_specs() -> str:
  """A one-line summary of every spec form and its range, used in error messages and ``--help``."""
  parts = []
  for name, kind in _KINDS.items():
    parts.append(name if kind.param is None else f"{name}<{kind.param}> ({kind.allowed})")
  return "; ".join(parts)


@dataclasses.dataclass(frozen=True)
class RiskMeasure:
  """A risk measure, higher is better: frozen and hashable, so it can be a static argument of ``jax.jit``.

  Build one with :func:`parse` (``parse("cvar0.1")``) or directly (``RiskMeasure("cvar", 0.1)``); ``str(measure)``
  parses back to an equal measure. Each entry point reduces the last axis.
  """
  name: str
  param: Optional[float] = None

  def __post_init__(self):
    value = _validate(self.name, self.param, None)
    object.__setattr__(self, "param", value)

  def __str__(self) -> str:
    return self.name if self.param is None else f"{self.name}{self.param!r}"

  @property
  def is_risk_averse(self) -> bool:
    """True for settings that weight bad outcomes more than the mean does (CVaR alpha < 1, eta < 0, lambda > 0, ...)."""
    return _KINDS[self.name].averse(self.param)

  @property
  def is_neutral(self) -> bool:
    """True when the measure is exactly the mean (neutral, cvar1, wang0, pow0, cpw1, lambda = 0)."""
    p = self.param
    return (self.name == "neutral" or (self.name == "cvar" and p == 1.0) or (self.name in ("wang", "pow") and p == 0.0)
            or (self.name == "cpw" and p == 1.0) or (self.name in ("meanstd", "meanvar", "semidev") and p == 0.0))

  @functools.cached_property
  def _g(self):
    g = _KINDS[self.name].distortion
    return None if g is None else functools.partial(_apply, g, self.param)

  # Each entry point is jitted with the measure as a static argument: eager calls compile once per shape, and
  # inside a caller's jit the inner jit is inlined.
  def from_samples(self, z):
    """The measure of samples ``z[..., N]`` in any order -> ``[...]``."""
    return _from_samples(self, measures.as_float(z))

  def from_quantiles(self, q):
    """The measure of quantile values ``q[..., N]`` at ``tau_hat_i = (2i - 1) / (2N)``, in level order -> ``[...]``."""
    return _from_quantiles(self, measures.as_float(q))

  def from_categorical(self, probs, atoms):
    """The measure of a categorical distribution ``probs[..., K]`` on ascending ``atoms[K]`` -> ``[...]``."""
    probs = measures.as_float(probs)
    return _from_categorical(self, probs, jnp.asarray(atoms, probs.dtype))

  @property
  def has_sampled_levels(self) -> bool:
    """True for the distorted expectations (neutral, cvar, var, wang, pow, cpw), which :meth:`sampled_levels` can
    read from sampled levels; False for the moment measures (meanstd, meanvar, semidev, entropic)."""
    return _KINDS[self.name].levels is not None

  def sampled_levels(self, tau):
    """IQN's distorted levels ``beta(tau)`` of uniform levels ``tau[...]`` (``beta = g^{-1}``): the measure is
    ``E_tau[F^{-1}(beta(tau))]``, so a generator of the quantile function read at them averages to the measure."""
    kind = _KINDS[self.name]
    if kind.levels is None:
      raise ValueError(f"risk measure {self} is not a distorted expectation, so it has no sampled levels; those "
                       f"that have: {', '.join(k for k, v in _KINDS.items() if v.levels is not None)}")
    return kind.levels(jnp.asarray(tau), self.param)

  def _moment(self, values, probs):
    p = self.param
    if self.name == "meanstd":
      return measures.mean_std(values, p, probs)
    if self.name == "meanvar":
      return measures.mean_variance(values, p, probs)
    if self.name == "semidev":
      return measures.mean_semideviation(values, p, probs)
    if self.name == "entropic":
      return measures.entropic(values, p, probs)
    raise AssertionError(self.name)


@functools.partial(jax.jit, static_argnums=0)
def _from_samples(measure: RiskMeasure, z):
  if measure.is_neutral:  # the mean, without ranking the samples (the distortion path would rank them)
    return measures.mean(z)
  if measure._g is not None:
    return measures.distorted_from_samples(z, measure._g)
  return measure._moment(z, None)


@functools.partial(jax.jit, static_argnums=0)
def _from_quantiles(measure: RiskMeasure, q):
  if measure.is_neutral:
    return measures.mean(q)
  if measure._g is not None:
    return measures.distorted_from_quantiles(q, measure._g)
  return measure._moment(q, None)


@functools.partial(jax.jit, static_argnums=0)
def _from_categorical(measure: RiskMeasure, probs, atoms):
  if measure.is_neutral:  # sum_k p_k atoms_k, without the CDF differences of the distortion path
    return measures.mean(atoms, probs)
  if measure._g is not None:
    return measures.distorted_from_categorical(probs, atoms, measure._g)
  return measure._moment(atoms, probs)


def _validate(name: str, param: Optional[float], spec: Optional[str]) -> Optional[float]:
  """Checks a (name, param) pair; errors quote ``spec`` (the user's text) when given. Returns param as a float."""
  if spec is None:
    spec = name if param is None else f"{name}{param!r}"
  kind = _KINDS.get(name)
  if kind is None:
    raise ValueError(f"risk spec {spec!r}: unknown measure {name!r}; allowed: {allowed_specs()}")
  if kind.param is None:
    if param is not None:
      raise ValueError(f"risk spec {spec!r}: {name!r} takes no number; allowed: {allowed_specs()}")
    return None
  if param is None:
    raise ValueError(f"risk spec {spec!r}: missing number: {name} needs {kind.param} ({kind.allowed}), "
                     f"e.g. {name}0.1")
  value = float(param)
  if not math.isfinite(value) or not kind.check(value):
    raise ValueError(f"risk spec {spec!r}: {kind.param} = {value!r} is out of range; allowed: {kind.allowed}")
  return value


def _apply(g, param, u):
  return g(u, param)


RANGE_KINDS = ("cvar", "wang", "pow")
"""Measures whose parameter can be a range (``cvar:0.05..1``): distortions whose ``g(u, param)`` takes a traced
parameter, so that each example of a batch can have its own level."""
_RANGE = re.compile(r"([a-z]+):(.*)\.\.(.*)", re.DOTALL)


@dataclasses.dataclass(frozen=True)
class RiskRange:
  """A family of risk measures ``name<level>`` for levels in ``[low, high]``, for an actor conditioned on the level.

  ``parse("cvar:0.05..1")``; ``str(r)`` parses back to an equal range. ``measure(level)`` is the fixed-level
  :class:`RiskMeasure`; ``from_samples(z, level)`` and ``from_categorical(probs, atoms, level)`` take the level as an
  array (one per example, broadcast against the leading axes), so that every transition of a batch can be scored at
  its own level inside one jitted update.
  """
  name: str
  low: float
  high: float

  def __post_init__(self):
    spec = str(self)
    if self.name not in RANGE_KINDS:
      raise ValueError(f"risk spec {spec!r}: a range needs a measure with a level; ranges are supported for "
                       f"{', '.join(RANGE_KINDS)}")
    low = _validate(self.name, self.low, spec)
    high = _validate(self.name, self.high, spec)
    if not low < high:
      raise ValueError(f"risk spec {spec!r}: the range must go from low to high ({low!r} is not below {high!r})")
    object.__setattr__(self, "low", low)
    object.__setattr__(self, "high", high)

  def __str__(self) -> str:
    return f"{self.name}:{self.low!r}..{self.high!r}"

  @property
  def is_risk_averse(self) -> bool:
    return _KINDS[self.name].averse(self.low)

  def contains(self, level: float) -> bool:
    return self.low <= float(level) <= self.high

  def measure(self, level: float) -> RiskMeasure:
    """The fixed-level measure ``name<level>``; a level outside the range is a ValueError naming the range."""
    if not self.contains(level):
      raise ValueError(f"risk level {level!r} is outside the trained range {self} (from {self.low!r} to "
                       f"{self.high!r})")
    return RiskMeasure(self.name, float(level))

  def from_samples(self, z, level):
    """The measure at ``level[...]`` of samples ``z[..., N]`` -> ``[...]``."""
    z = measures.as_float(z)
    level = jnp.broadcast_to(jnp.asarray(level, z.dtype), z.shape[:-1])
    g = _KINDS[self.name].distortion
    flat = jax.vmap(lambda zb, lb: measures.distorted_from_samples(zb, functools.partial(_apply, g, lb)))
    return flat(z.reshape((-1, z.shape[-1])), level.reshape(-1)).reshape(z.shape[:-1])

  has_sampled_levels = True

  def sampled_levels(self, tau, level):
    """:meth:`RiskMeasure.sampled_levels` at ``level[...]``, one per row of ``tau[..., N]`` -> ``[..., N]``."""
    tau = jnp.asarray(tau)
    level = jnp.broadcast_to(jnp.asarray(level, tau.dtype), tau.shape[:-1])[..., None]
    return _KINDS[self.name].levels(tau, level)

  def from_categorical(self, probs, atoms, level):
    """The measure at ``level[...]`` of ``probs[..., K]`` on ascending ``atoms[K]`` -> ``[...]``."""
    probs = measures.as_float(probs)
    atoms = jnp.asarray(atoms, probs.dtype)
    level = jnp.broadcast_to(jnp.asarray(level, probs.dtype), probs.shape[:-1])
    g = _KINDS[self.name].distortion
    flat = jax.vmap(lambda pb, lb: measures.distorted_from_categorical(pb, atoms, functools.partial(_apply, g, lb)))
    return flat(probs.reshape((-1, probs.shape[-1])), level.reshape(-1)).reshape(probs.shape[:-1])


def _parse_range(spec: str, text: str) -> RiskRange:
  match = _RANGE.fullmatch(text)
  if not match:
    raise ValueError(f"risk spec {spec!r}: a range is written <measure>:<low>..<high>, e.g. cvar:0.05..1")
  name, low, high = match.group(1), match.group(2).strip(), match.group(3).strip()
  if name in _KINDS and _KINDS[name].param is None:
    raise ValueError(f"risk spec {spec!r}: {name!r} takes no level, so it has no range; ranges are supported for "
                     f"{', '.join(RANGE_KINDS)}")
  for part, which in ((low, "low"), (high, "high")):
    if not _NUMBER.fullmatch(part):
      raise ValueError(f"risk spec {spec!r}: malformed {which} end {part!r}; write the range like cvar:0.05..1")
  return RiskRange(name, float(low), float(high))


def parse(spec: str):
  """Parses ``neutral``, ``cvar<alpha>``, ``var<alpha>``, ``wang<eta>``, ``pow<eta>``, ``cpw<eta>``,
  ``meanstd<lambda>``, ``meanvar<lambda>``, ``semidev<lambda>``, ``entropic<beta>`` into a :class:`RiskMeasure`,
  and a range of levels ``cvar:0.05..1``, ``wang:-1..0``, ``pow:-2..0`` into a :class:`RiskRange`; numbers like
  ``0.1``, ``-0.75``, ``1e-2``. Raises ``ValueError`` naming the spec, the problem and what is allowed."""
  if isinstance(spec, (RiskMeasure, RiskRange)):
    return spec
  if not isinstance(spec, str):
    raise ValueError(f"risk spec must be a string, got {spec!r}; allowed: {allowed_specs()}")
  text = spec.strip()
  if ":" in text:
    return _parse_range(spec, text)
  match = _SPEC.fullmatch(text)
  if not match:
    raise ValueError(f"risk spec {spec!r}: expected a measure name then a number (e.g. cvar0.1); "
                     f"allowed: {allowed_specs()}")
  name, number = match.group(1), match.group(2)
  if name not in _KINDS and not number:
    # "cvarx": a known measure followed by letters only reads as a malformed number, not an unknown measure.
    prefixes = [k for k in _KINDS if name.startswith(k) and _KINDS[k].param is not None]
    if prefixes:
      known = max(prefixes, key=len)
      name, number = known, text[len(known):]
  kind = _KINDS.get(name)
  if kind is not None and kind.param is not None and number and not _NUMBER.fullmatch(number):
    raise ValueError(f"risk spec {spec!r}: malformed number {number!r} for {kind.param}; write it like 0.1, -0.75 "
                     f"or 1e-2 ({kind.allowed})")
  param = float(number) if number and _NUMBER.fullmatch(number) else (number or None)
  return RiskMeasure(name, _validate(name, param, spec))
