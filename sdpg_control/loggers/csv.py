"""CSV logger: one file per label, a header fixed by the first row."""
import csv
import os
from typing import Sequence

from sdpg_control.loggers import base


class CSVLogger(base.Logger):
  """Appends rows to ``directory/label.csv``.

  The columns are those of the first row ever written to the file (an existing file keeps its header, so a resumed run
  appends to it). A later row with a key that is not a column adds the column: the file is rewritten once, atomically,
  with the wider header and empty cells in the earlier rows (a run resumed by a newer version that logs more metrics
  keeps its history, nothing is dropped); a missing key is written as an empty cell. Each row is flushed, so a killed
  run loses nothing it logged.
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
      self._widen(list(self._fields) + unknown)
    writer = csv.DictWriter(self._open(), fieldnames=self._fields)
    writer.writerow({k: base.to_scalar(v) for k, v in data.items()})
    self._file.flush()

  def _widen(self, fields: list) -> None:
    """Rewrites the file with the header ``fields`` (a superset of the current one), atomically."""
    self.close()
    rows = []
    if os.path.exists(self.path):
      with open(self.path, newline="") as f:
        rows = list(csv.DictReader(f))
    tmp = self.path + ".tmp"
    with open(tmp, "w", newline="") as f:
      writer = csv.DictWriter(f, fieldnames=fields)
      writer.writeheader()
      writer.writerows(rows)
    os.replace(tmp, self.path)
    self._fields = fields

  def _open(self):
    if self._file is None:
      self._file = open(self.path, "a", newline="")
    return self._file

  def close(self) -> None:
    if self._file is not None:
      self._file.close()
      self._file = None
