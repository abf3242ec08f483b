"""Risky events: how a task variant or a perturbation wrapper reports what happened, and how to read it back.

An *event source* is any object in an environment's stack (a wrapper, or the dm_control ``task`` at the bottom) that
defines, as its own attributes,

- ``risk_events``: the number of risky events in the current episode (reset to 0 by ``reset``), and
- ``risk_event``: whether the last control step had one.

``episode_risk_events(env)`` sums ``risk_events`` over every source in the stack (None when there is none), so an
``ActionRepeat`` of four control steps, or a penalised task under a push wrapper, counts every event once.
"""
from typing import Any, Iterator, Optional

import numpy as np


class EventCounter:
  """Mix-in for event sources: call ``_reset_events`` at an episode start and ``_record_event(bool)`` every step."""

  risk_events: int = 0
  risk_event: bool = False

  def _reset_events(self) -> None:
    self.risk_events = 0
    self.risk_event = False

  def _record_event(self, happened: bool) -> None:
    self.risk_event = bool(happened)
    self.risk_events += int(happened)


def _layers(environment) -> Iterator[Any]:
  """The environment, every environment it wraps (through ``_environment``), and the innermost one's ``task``."""
  seen = set()
  layer = environment
  while layer is not None and id(layer) not in seen:
    seen.add(id(layer))
    yield layer
    inner = vars(layer).get("_environment") if hasattr(layer, "__dict__") else None
    if inner is None:
      task = vars(layer).get("_task") if hasattr(layer, "__dict__") else None  # dm_control's control.Environment
      if task is not None:
        yield task
    layer = inner


def event_sources(environment) -> list:
  """The event sources in the stack of ``environment``, outermost first."""
  return [layer for layer in _layers(environment) if isinstance(layer, EventCounter)]


def episode_risk_events(environment) -> Optional[int]:
  """Risky events so far in the current episode, summed over the stack; None if the environment reports none."""
  sources = event_sources(environment)
  if not sources:
    return None
  return sum(source.risk_events for source in sources)


def wrapper_random_states(environment) -> list:
  """The ``numpy.random.RandomState`` of every wrapper in the stack that owns one (``.random``), outermost first."""
  # A dm_control task keeps its RandomState as ``_random`` behind a property, so it is not picked up here.
  return [vars(layer)["random"] for layer in _layers(environment)
          if hasattr(layer, "__dict__") and isinstance(vars(layer).get("random"), np.random.RandomState)]
