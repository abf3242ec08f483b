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


def test_claimed_core_takes_a_core_no_one_holds_and_lets_it_go(tmp_path):
  # flock locks belong to the open file, so a second claim in this process sees the first one's lock.
  with cores.claimed_core(str(tmp_path), cores=[4, 6], pin=False) as a:
    with cores.claimed_core(str(tmp_path), cores=[4, 6], pin=False) as b:
      with cores.claimed_core(str(tmp_path), cores=[4, 6], pin=False) as c:
        assert (a, b, c) == (4, 6, None)      # both held: the third runs unpinned
  with cores.claimed_core(str(tmp_path), cores=[4, 6], pin=False) as again:
    assert again == 4                          # released on exit


def test_claimed_core_pins_every_thread_and_restores_the_affinity(tmp_path):
  import os
  before = os.sched_getaffinity(0)
  core = cores.available_cores()[-1]
  started = threading.Event()
  stop = threading.Event()
  worker = threading.Thread(target=lambda: (started.set(), stop.wait(10)))
  worker.start()
  started.wait(10)
  try:
    with cores.claimed_core(str(tmp_path), cores=[core]) as got:
      assert got == core
      assert os.sched_getaffinity(0) == {core}
      assert os.sched_getaffinity(worker.native_id) == {core}   # a thread started before the claim moves too
    assert os.sched_getaffinity(0) == before
  finally:
    stop.set()
    worker.join()
