"""sdpg_control.experiments.cores: the core pool of concurrent jobs and the pinning of a child process."""
import subprocess
import sys
import threading

from sdpg_control.experiments import cores


def test_pool_hands_each_concurrent_job_its_own_core_and_takes_it_back():
  pool = cores.CorePool(2, cores=[3, 5, 7])
  assert pool.enabled
  with pool.core() as a, pool.core() as b:
    assert {a, b} == {3, 5}           # the first `jobs` cores, one each
  seen, barrier = [], threading.Barrier(2)

  def job():
    with pool.core() as core:
      seen.append(core)
      barrier.wait(timeout=10)        # both jobs hold a core at once
  threads = [threading.Thread(target=job) for _ in range(2)]
  for t in threads:
    t.start()
  for t in threads:
    t.join(timeout=10)
  assert sorted(seen) == [3, 5]


def test_pool_does_not_pin_a_lone_job_or_more_jobs_than_cores():
  for jobs in (1, 3):
    pool = cores.CorePool(jobs, cores=[0, 1])
    assert not pool.enabled
    with pool.core() as core:
      assert core is None
  assert cores.preexec(None) is None


def test_preexec_pins_the_child_to_the_core():
  core = cores.available_cores()[-1]
  out = subprocess.run([sys.executable, "-c", "import os; print(sorted(os.sched_getaffinity(0)))"],
                       capture_output=True, text=True, check=True, preexec_fn=cores.preexec(core))
  assert out.stdout.strip() == f"[{core}]"
