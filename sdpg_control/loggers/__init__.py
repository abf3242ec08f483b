"""Loggers: terminal, CSV (one file per label), fan-out and time throttling."""
from sdpg_control.loggers.base import Dispatcher, Logger, NoOpLogger, TimeFilter
from sdpg_control.loggers.csv import CSVLogger
from sdpg_control.loggers.terminal import TerminalLogger


def make_default_logger(label: str, directory: str | None = None, time_delta: float = 1.0,
                        print_to_terminal: bool = True) -> Logger:
  """CSV (every row, when ``directory`` is given) plus a terminal logger throttled to one row per ``time_delta`` s."""
  loggers: list[Logger] = []
  if directory is not None:
    loggers.append(CSVLogger(directory, label))
  if print_to_terminal:
    loggers.append(TimeFilter(TerminalLogger(label), time_delta))
  return Dispatcher(loggers)


__all__ = ["CSVLogger", "Dispatcher", "Logger", "NoOpLogger", "TerminalLogger", "TimeFilter", "make_default_logger"]
