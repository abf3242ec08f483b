"""Atomic, pickle-free checkpoints: nested dicts / lists of arrays and JSON scalars in one ``.npz`` file.

A checkpoint is written to a temporary file in the same folder, flushed to disk and renamed over its final name, so a
killed run never leaves a half-written file under a checkpoint's name. Arrays go into the zip as ``.npy`` members,
everything else (ints of any size, floats, strings, None, the nesting) into a JSON member; loading uses
``allow_pickle=False``, so a checkpoint cannot run code. A truncated or corrupted file raises :class:`CheckpointError`.
"""
import glob
import json
import os
import re
import zipfile
from typing import Any, Optional

import numpy as np

FORMAT_VERSION = 1
_ARRAY = "__array__"


class CheckpointError(Exception):
  """A checkpoint that cannot be read (truncated, corrupted) or does not fit the run being restored."""


def _encode(obj: Any, arrays: dict) -> Any:
  if isinstance(obj, dict):
    if not all(isinstance(k, str) for k in obj):
      raise TypeError(f"checkpoint dict keys must be strings, got {list(obj)}")
    return {k: _encode(v, arrays) for k, v in obj.items()}
  if isinstance(obj, (list, tuple)):
    return [_encode(v, arrays) for v in obj]
  if isinstance(obj, (bool, str, type(None))):
    return obj
  if isinstance(obj, (int, float)) and not isinstance(obj, np.generic):
    return obj
  array = np.asarray(obj)
  if array.dtype == object:
    raise TypeError(f"cannot checkpoint an object array ({type(obj)})")
  name = f"a{len(arrays)}"
  arrays[name] = array
  return {_ARRAY: name}


def _decode(obj: Any, archive) -> Any:
  if isinstance(obj, dict):
    if set(obj) == {_ARRAY}:
      return archive[obj[_ARRAY]]
    return {k: _decode(v, archive) for k, v in obj.items()}
  if isinstance(obj, list):
    return [_decode(v, archive) for v in obj]
  return obj


def save(path: str, tree: dict) -> None:
  """Writes ``tree`` (nested dicts / lists of arrays and JSON scalars) to ``path`` atomically."""
  arrays: dict = {}
  meta = {"format_version": FORMAT_VERSION, "tree": _encode(tree, arrays)}
  arrays["__meta__"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
  directory = os.path.dirname(os.path.abspath(path))
  os.makedirs(directory, exist_ok=True)
  tmp = os.path.join(directory, f".{os.path.basename(path)}.tmp-{os.getpid()}")
  try:
    with open(tmp, "wb") as f:
      np.savez(f, **arrays)
      f.flush()
      os.fsync(f.fileno())
    os.replace(tmp, path)
  finally:
    if os.path.exists(tmp):
      os.remove(tmp)
  try:
    fd = os.open(directory, os.O_RDONLY)
    os.fsync(fd)
    os.close(fd)
  except OSError:
    pass


def load(path: str) -> dict:
  """Reads a checkpoint written by :func:`save`; every array is read (and CRC-checked) before returning."""
  try:
    with np.load(path, allow_pickle=False) as archive:
      meta = json.loads(bytes(archive["__meta__"]).decode())
      if meta.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format {meta.get('format_version')!r}, expected {FORMAT_VERSION}")
      arrays = {name: archive[name] for name in archive.files if name != "__meta__"}
  except CheckpointError:
    raise
  except FileNotFoundError:
    raise CheckpointError(f"{path}: no such checkpoint") from None
  except (zipfile.BadZipFile, ValueError, KeyError, OSError, EOFError, UnicodeDecodeError,
          json.JSONDecodeError) as e:
    raise CheckpointError(f"{path}: corrupt or truncated checkpoint ({type(e).__name__}: {e})") from None
  return _decode(meta["tree"], arrays)


_NAME = re.compile(r"ckpt_(\d+)\.npz$")


class Checkpointer:
  """Keeps the last ``keep`` checkpoints ``ckpt_<env_steps>.npz`` of a run in ``directory``."""

  def __init__(self, directory: str, keep: int = 3):
    if keep < 1:
      raise ValueError(f"keep must be >= 1, got {keep}")
    self.directory = directory
    self.keep = keep

  def paths(self) -> list[str]:
    """Existing checkpoints, oldest first."""
    found = [(int(m.group(1)), p) for p in glob.glob(os.path.join(self.directory, "ckpt_*.npz"))
             if (m := _NAME.search(os.path.basename(p)))]
    return [p for _, p in sorted(found)]

  def latest(self) -> Optional[str]:
    paths = self.paths()
    return paths[-1] if paths else None

  def save(self, step: int, tree: dict) -> str:
    path = os.path.join(self.directory, f"ckpt_{int(step):010d}.npz")
    save(path, tree)
    for old in self.paths()[:-self.keep]:
      os.remove(old)
    return path
