"""CSV logger: one file per label, a header fixed by the first row."""
import csv
import os
from typing import Sequence

from sdpg_control.loggers import base


class CSVLogger(base.Logger):
  """Appends rows to ``directory/label.csv``.

  The columns are those of the first row ever written to the file (an existing file keeps its header, so a resumed run
  appends to it). A later row with a key that is not a column raises ``ValueError`` rather than dropping data; a
  missing key is written as an empty cell. Each row is flushed, so a killed run loses nothing it logged.
  """

  def __init__(self, directory: str, label: str):
    os.makedirs(directory, exist_ok=True)
    self.path = os.path.join(directory, f"{label}.csv")
    self._fields: Sequence[str] | None = None
    if os.path.exists(self.path) and os.path.getsize(self.path) > 0:
      with open(self.path, newline="") as f:
        header = next(csv.reader(f), None)
      self._fields = header or None
    self._file = None

  def write(self, data: base.LoggingData) -> None:
    if self._fields is None:
      self._fields = list(data.keys())
      self._open().write(",".join(self._fields) + "\n")
    unknown = [k for k in data if k not in self._fields]
    if unknown:
      raise ValueError(f"{self.path}: keys {unknown} are not among the columns {list(self._fields)}")
    writer = csv.DictWriter(self._open(), fieldnames=self._fields)
    writer.writerow({k: base.to_scalar(v) for k, v in data.items()})
    self._file.flush()

  def _open(self):
    if self._file is None:
      self._file = open(self.path, "a", newline="")
    return self._file

  def close(self) -> None:
    if self._file is not None:
      self._file.close()
      self._file = None
