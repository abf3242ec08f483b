"""Which code trained a run: the git commit of the checkout, recorded in the run's config.json.

Re-running a seed on later code does not retrace the run (numerics move), and a resumed run may span several
commits, so config.json keeps a list, one entry per stretch of training:
``[{"commit": sha, "dirty": bool, "from_frames": frames}, ...]``.
"""
import os
import subprocess
from typing import Optional

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def code_version(root: str = ROOT) -> Optional[dict]:
  """{"commit": the checkout's HEAD, "dirty": tracked files differ from it} of the git checkout at ``root``; None
  where there is no git or no checkout (an installed copy, a tarball)."""
  def git(*args):
    return subprocess.run(["git", "-C", root, *args], capture_output=True, text=True, timeout=10, check=True).stdout

  try:
    commit = git("rev-parse", "--verify", "HEAD").strip()
    dirty = bool(git("status", "--porcelain", "--untracked-files=no").strip())
  except (OSError, subprocess.SubprocessError):
    return None
  return {"commit": commit, "dirty": dirty}


def extend_history(history, version: Optional[dict], frames: int) -> list:
  """The run's code history after a (re)start at ``frames``: ``history`` (a list, or None for a run that recorded
  none) with ``version`` appended as ``{**version, "from_frames": frames}`` unless it is the last entry's version.
  An unknown version (None) is recorded as ``{"commit": None, "dirty": None, ...}`` so the gap shows."""
  history = list(history or [])
  version = version or {"commit": None, "dirty": None}
  if history and {k: history[-1].get(k) for k in ("commit", "dirty")} == version:
    return history
  return history + [{**version, "from_frames": int(frames)}]
