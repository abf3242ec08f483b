"""Logger interface and the small combinators: fan-out and time throttling."""
import abc
import time
from typing import Any, Mapping, Sequence

LoggingData = Mapping[str, Any]


class Logger(abc.ABC):
  """Writes one row of scalars at a time."""

  @abc.abstractmethod
  def write(self, data: LoggingData) -> None:
    """Writes ``data`` (a flat mapping of names to scalars or strings)."""

  def close(self) -> None:
    """Flushes and releases whatever the logger holds."""


class Dispatcher(Logger):
  """Writes every row to several loggers."""

  def __init__(self, loggers: Sequence[Logger]):
    self._loggers = list(loggers)

  def write(self, data: LoggingData) -> None:
    for logger in self._loggers:
      logger.write(data)

  def close(self) -> None:
    for logger in self._loggers:
      logger.close()


class TimeFilter(Logger):
  """Passes a row on at most once every ``time_delta`` seconds (always the first one); drops the rest."""

  def __init__(self, logger: Logger, time_delta: float, clock=time.monotonic):
    self._logger = logger
    self._time_delta = float(time_delta)
    self._clock = clock
    self._last = None

  def write(self, data: LoggingData) -> None:
    now = self._clock()
    if self._last is None or now - self._last >= self._time_delta:
      self._last = now
      self._logger.write(data)

  def close(self) -> None:
    self._logger.close()


class NoOpLogger(Logger):
  def write(self, data: LoggingData) -> None:
    pass


def to_scalar(value: Any) -> Any:
  """numpy / jax scalars to Python numbers; strings and numbers unchanged."""
  if hasattr(value, "item") and getattr(value, "size", 1) == 1:
    return value.item()
  return value
