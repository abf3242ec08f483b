"""Starting Ray for this toolkit: its workers are the training itself (sweep trials, distributed actors)."""
import os

NICENESS_VARIABLE = "RAY_worker_niceness"


def init(**kwargs) -> None:
  """``ray.init`` with quiet logging and worker processes at niceness 0 (``RAY_worker_niceness`` set beforehand
  overrides it; a cluster joined through ``address=`` keeps its own setting).

  Ray starts its workers at niceness 15, meant for light tasks beside a busy driver. Here the workers do the work,
  and at niceness 15 any busy niceness-0 process (a learner, another job) takes almost all of a shared core: a test
  sweep of two tiny trials beside two busy processes took 369 s at 15 and 34 s at 0 (the 2-core development
  machine, 2026-12-16: two ``python3 -c "while True: pass"`` at niceness 0, then ``RAY_worker_niceness=15`` or
  ``0`` with ``pytest -p no:xdist tests/test_ray.py::test_sweep_reports_a_failed_trial_and_finishes_the_others``)."""
  import ray
  os.environ.setdefault(NICENESS_VARIABLE, "0")
  ray.init(include_dashboard=False, log_to_driver=False, logging_level="ERROR", **kwargs)
