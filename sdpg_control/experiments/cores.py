"""One training process per core: pinning a process to a CPU core, and handing cores out to concurrent jobs.

jax 0.10's CPU runtime sizes its thread pool by the process's CPU affinity and does not honour XLA's single-thread
flag: with ``--xla_cpu_multi_thread_eigen=false`` a jitted matmul loop still keeps 5 threads busy, pinned to one core
2 (the caller and one worker; ``benchmarks/pinning_speed.py``). So two training processes on a 2-core machine share
both cores unless each is pinned to its own; pinned, two D4PG recipe runs made 1.18x the frames/s of the free pair
(median of 3 alternating rounds, 1.17-1.28; ``benchmarks/results/pinning_speed.md``). Pinning is what jax's
maintainers give for bounding a process's threads (jax-ml/jax#1539); it must happen before XLA's backend starts,
so a child process is pinned at its start (``preexec``) or from the shell (``taskset -c N``).
"""
import contextlib
import fcntl
import os
import queue
import tempfile
from typing import Callable, Iterator, Optional, Sequence

LOCK_DIR = os.path.join(tempfile.gettempdir(), "sdpg_control_cores")


def available_cores() -> list[int]:
  """The cores this process may run on, sorted."""
  return sorted(os.sched_getaffinity(0))


def preexec(core: Optional[int]) -> Optional[Callable[[], None]]:
  """A ``subprocess.Popen(preexec_fn=...)`` that pins the child to ``core`` before it starts (None: not pinned)."""
  if core is None:
    return None
  return lambda: os.sched_setaffinity(0, {core})


class CorePool:
  """Cores for ``jobs`` concurrent jobs, one each (thread-safe). Pins only when 2 <= jobs <= the available cores:
  a lone job keeps every core (XLA's pool spans them), and more jobs than cores share them anyway."""

  def __init__(self, jobs: int, cores: Optional[list[int]] = None):
    cores = available_cores() if cores is None else list(cores)
    self.enabled = 2 <= jobs <= len(cores)
    self._free: "queue.Queue[int]" = queue.Queue()
    for core in cores[:jobs] if self.enabled else []:
      self._free.put(core)

  @contextlib.contextmanager
  def core(self) -> Iterator[Optional[int]]:
    """A free core for the duration of the block (None when the pool does not pin)."""
    if not self.enabled:
      yield None
      return
    core = self._free.get()
    try:
      yield core
    finally:
      self._free.put(core)


@contextlib.contextmanager
def claimed_core(lock_dir: str = LOCK_DIR, cores: Optional[Sequence[int]] = None,
                 pin: bool = True) -> Iterator[Optional[int]]:
  """Claims a core no other process on this machine holds (an exclusive ``flock`` on ``lock_dir/core<N>.lock``) and
  pins this process to it for the block, then restores its affinity; yields None, unpinned, when every core is held.

  For processes started by something that cannot pin them (the Ray workers of ``sweep.run_sweep``). A process that
  dies lets its lock go with it. Pinning a process whose XLA backend already started bounds its threads just the
  same (they inherit nothing; they are moved).
  """
  cores = available_cores() if cores is None else list(cores)
  os.makedirs(lock_dir, exist_ok=True)
  for core in cores:
    handle = open(os.path.join(lock_dir, f"core{core}.lock"), "a")
    try:
      fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
      handle.close()
      continue
    before = os.sched_getaffinity(0) if pin else None
    try:
      if pin:
        _pin_all_threads({core})
      yield core
    finally:
      if pin:
        _pin_all_threads(before)
      fcntl.flock(handle, fcntl.LOCK_UN)
      handle.close()
    return
  yield None


def _pin_all_threads(allowed) -> None:
  """Sets the affinity of every thread of this process (``sched_setaffinity(0)`` moves the calling thread only)."""
  for tid in os.listdir(f"/proc/{os.getpid()}/task"):
    try:
      os.sched_setaffinity(int(tid), allowed)
    except (ProcessLookupError, OSError):
      pass   # a thread that ended meanwhile
