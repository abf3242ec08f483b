"""Declared rules for config fields, and the one check that walks them.

Every field of a config dataclass is declared with :func:`setting`, which attaches the rule of the values it accepts
(a range, a type, a choice, sizes); relations between fields (``min_replay_size <= max_replay_size``) are a class
attribute ``RELATIONS`` of :class:`Relation`. :class:`Validated` runs :func:`validate` after construction, so a bad
value raises :class:`ConfigError` (a ``ValueError``) with one line naming the field, the value and what is allowed,
and a field declared without a rule is refused on the first construction::

  @dataclasses.dataclass(frozen=True)
  class MyConfig(Validated):
    batch_size: int = setting(256, Int(low=1))
    RELATIONS: ClassVar[tuple] = ()
"""
import dataclasses
import math
from typing import Any, Callable, ClassVar, Optional as _Optional, Sequence

RULE_KEY = "rule"


class ConfigError(ValueError):
  """A config value that its field's rule (or a relation between fields) does not allow."""


class Rule:
  """What one field accepts: ``accepts(value)`` is true for allowed values; ``describe()`` says which those are."""

  def accepts(self, value) -> bool:
    raise NotImplementedError

  def describe(self) -> str:
    raise NotImplementedError


def _is_int(value) -> bool:
  return isinstance(value, int) and not isinstance(value, bool)


def _bounds_text(low, high, low_open, high_open) -> str:
  parts = []
  if low is not None:
    parts.append(f"{'>' if low_open else '>='} {low:g}")
  if high is not None:
    parts.append(f"{'<' if high_open else '<='} {high:g}")
  return " and ".join(parts)


def _in_bounds(value, low, high, low_open, high_open) -> bool:
  if low is not None and (value < low or (low_open and value == low)):
    return False
  if high is not None and (value > high or (high_open and value == high)):
    return False
  return True


@dataclasses.dataclass(frozen=True)
class Int(Rule):
  """An int (not a bool) in ``[low, high]`` (either bound may be None)."""
  low: _Optional[int] = None
  high: _Optional[int] = None

  def accepts(self, value):
    return _is_int(value) and _in_bounds(value, self.low, self.high, False, False)

  def describe(self):
    bounds = _bounds_text(self.low, self.high, False, False)
    return f"an int {bounds}".strip()


@dataclasses.dataclass(frozen=True)
class Float(Rule):
  """A finite number (int or float, not a bool) within the bounds; ``*_open`` excludes the bound itself."""
  low: _Optional[float] = None
  high: _Optional[float] = None
  low_open: bool = False
  high_open: bool = False

  def accepts(self, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
      return False
    return _in_bounds(value, self.low, self.high, self.low_open, self.high_open)

  def describe(self):
    bounds = _bounds_text(self.low, self.high, self.low_open, self.high_open)
    return f"a finite number {bounds}".strip()


@dataclasses.dataclass(frozen=True)
class Choice(Rule):
  """One of ``options``."""
  options: tuple

  def accepts(self, value):
    return value in self.options

  def describe(self):
    return "one of " + ", ".join(repr(o) for o in self.options)


@dataclasses.dataclass(frozen=True)
class Sizes(Rule):
  """Layer sizes: a tuple of ints in [1, ``max_size``], between ``min_len`` and ``max_len`` of them."""
  min_len: int = 1
  max_len: _Optional[int] = None
  max_size: int = 65_536

  def accepts(self, value):
    if not isinstance(value, tuple) or not all(_is_int(v) and 1 <= v <= self.max_size for v in value):
      return False
    return len(value) >= self.min_len and (self.max_len is None or len(value) <= self.max_len)

  def describe(self):
    count = (f"exactly {self.min_len}" if self.max_len == self.min_len else
             f"{self.min_len} or more" if self.max_len is None else f"{self.min_len} to {self.max_len}")
    return f"a tuple of {count} layer sizes, each an int from 1 to {self.max_size}"


@dataclasses.dataclass(frozen=True)
class Optional(Rule):
  """None, or a value that ``rule`` accepts."""
  rule: Rule

  def accepts(self, value):
    return value is None or self.rule.accepts(value)

  def describe(self):
    return f"None or {self.rule.describe()}"


@dataclasses.dataclass(frozen=True)
class Check(Rule):
  """A value for which ``predicate(value)`` is true; ``text`` says what that is (e.g. "a risk spec: ...")."""
  predicate: Callable[[Any], bool]
  text: str

  def accepts(self, value):
    try:
      return bool(self.predicate(value))
    except (TypeError, ValueError):
      return False

  def describe(self):
    return self.text


@dataclasses.dataclass(frozen=True)
class Relation:
  """A rule between fields: ``holds(config)`` must be true; ``text`` states it (e.g. "min_replay_size <= ...")."""
  fields: tuple
  holds: Callable[[Any], bool]
  text: str


def at_most(small: str, large: str) -> Relation:
  """The relation ``small <= large`` between two fields (e.g. a replay's batch size and its warm-up)."""
  return Relation((small, large), lambda c: getattr(c, small) <= getattr(c, large), f"{large} >= {small}")


REPLAY_RELATIONS = (at_most("batch_size", "min_replay_size"), at_most("min_replay_size", "max_replay_size"))
"""What every agent's replay fields must satisfy: a warm-up of at least one batch, within the capacity."""


def setting(default, rule: Rule, **field_kwargs):
  """A dataclass field with a default and the rule of the values it accepts."""
  if not isinstance(rule, Rule):
    raise TypeError(f"setting rule must be a validation.Rule, got {rule!r}")
  return dataclasses.field(default=default, metadata={RULE_KEY: rule}, **field_kwargs)


def rule_of(config_cls, name: str) -> Rule:
  """The declared rule of field ``name`` of ``config_cls``."""
  for f in dataclasses.fields(config_cls):
    if f.name == name:
      return f.metadata[RULE_KEY]
  raise KeyError(name)


def validate(config) -> None:
  """Raises :class:`ConfigError` for the first field (in declaration order) or relation that ``config`` breaks.

  The message is one line: ``<Class>.<field> = <value> is not allowed; allowed: <what is>``. A field declared
  without a rule raises TypeError: every field states what it accepts.
  """
  cls = type(config)
  for f in dataclasses.fields(config):
    rule = f.metadata.get(RULE_KEY)
    if rule is None:
      raise TypeError(f"{cls.__name__}.{f.name} declares no rule; declare it with validation.setting(default, rule)")
    value = getattr(config, f.name)
    if not rule.accepts(value):
      raise ConfigError(f"{cls.__name__}.{f.name} = {value!r} is not allowed; allowed: {rule.describe()}")
  for relation in getattr(cls, "RELATIONS", ()):
    if not relation.holds(config):
      values = ", ".join(f"{name} = {getattr(config, name)!r}" for name in relation.fields)
      raise ConfigError(f"{cls.__name__}: {values} is not allowed; allowed: {relation.text}")


class Validated:
  """Mixin of config dataclasses: every construction (and ``dataclasses.replace``) is validated."""
  RELATIONS: ClassVar[Sequence[Relation]] = ()

  def __post_init__(self):
    validate(self)
