"""A readable one-line-per-row terminal logger."""
import sys
from typing import TextIO

from sdpg_control.loggers import base


def format_value(value) -> str:
  value = base.to_scalar(value)
  if isinstance(value, bool) or isinstance(value, str):
    return str(value)
  if isinstance(value, int):
    return f"{value:d}"
  if isinstance(value, float):
    if value != 0 and (abs(value) >= 1e5 or abs(value) < 1e-3):
      return f"{value:.3e}"
    return f"{value:.3f}"
  return str(value)


class TerminalLogger(base.Logger):
  """Prints ``[label] key = value | key = value`` rows."""

  def __init__(self, label: str = "", stream: TextIO | None = None):
    self._label = label
    self._stream = stream

  def write(self, data: base.LoggingData) -> None:
    stream = self._stream or sys.stdout
    body = " | ".join(f"{k.replace('_', ' ').title()} = {format_value(v)}" for k, v in data.items())
    prefix = f"[{self._label.title()}] " if self._label else ""
    print(prefix + body, file=stream, flush=True)
