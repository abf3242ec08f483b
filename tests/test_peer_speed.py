"""benchmarks/peer_speed.py: its agent names and the one-thread variant's environment (in subprocesses: the script's
absl flags would collide with other benchmark scripts' in this process)."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "benchmarks", "peer_speed.py")


def test_an_unknown_agent_is_refused_by_name():
  result = subprocess.run([sys.executable, SCRIPT, "--agents=sbx_td3,d4pg_t2"], capture_output=True, text=True,
                          cwd=ROOT)
  assert result.returncode != 0
  assert "d4pg_t2" in result.stderr and "_t1" in result.stderr


def test_t1_runs_the_same_agent_on_one_xla_thread():
  code = f"""
import importlib.util, json, os
os.environ["XLA_FLAGS"] = "--xla_dump_to=/nowhere"
spec = importlib.util.spec_from_file_location("peer_speed", {SCRIPT!r})
m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)
print(json.dumps([m.known("d4pg_d2_t1"), m.known("sbx_td3_t1"), m.known("d4pg_t2"),
                  m.environment("sbx_td3_t1")["XLA_FLAGS"], m.environment("d4pg")["XLA_FLAGS"]]))
"""
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
  import json
  known_d2, known_sbx, known_bad, flags_t1, flags_default = json.loads(result.stdout.strip().splitlines()[-1])
  assert (known_d2, known_sbx, known_bad) == (True, True, False)
  # the caller's own flags kept, the single-thread ones appended; untouched without _t1
  assert flags_t1 == "--xla_dump_to=/nowhere --xla_cpu_multi_thread_eigen=false"
  assert flags_default == "--xla_dump_to=/nowhere"


def test_a_core_this_process_may_not_use_is_refused_by_name():
  # os.cpu_count() + 7 is never among this process's cores; the refusal comes before any measurement
  bad = os.cpu_count() + 7
  result = subprocess.run([sys.executable, SCRIPT, "--agents=d4pg", f"--cpu={bad}"], capture_output=True, text=True,
                          cwd=ROOT)
  assert result.returncode != 0
  assert f"--cpu={bad}: not a core this process may use; allowed: " in result.stderr


def test_the_time_split_is_the_median_milliseconds_per_frame_in_and_outside_the_updates():
  code = f"""
import importlib.util, json
spec = importlib.util.spec_from_file_location("peer_speed", {SCRIPT!r})
m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)
rows = [{{"agent": "sbx_td3", "update_seconds": 5.0, "wall_seconds": 7.0}},
        {{"agent": "sbx_td3", "update_seconds": 4.0, "wall_seconds": 7.5}},
        {{"agent": "sbx_td3", "update_seconds": 6.0, "wall_seconds": 8.0}},
        {{"agent": "d4pg", "update_seconds": 6.0, "wall_seconds": 7.0}},
        {{"agent": "old", "env_steps_per_second": 100.0}}]
split = m.time_split(rows, 1000)
print(json.dumps([split, "ms per frame in updates" in m.markdown({{}}, split)]))
"""
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
  import json
  split, has_table = json.loads(result.stdout.strip().splitlines()[-1])
  # sbx_td3 over 1000 frames: updates 5.0, 4.0, 6.0 s -> median 5.0 s -> 5.0 ms per frame; outside them 7.0 - 5.0 = 2.0,
  # 7.5 - 4.0 = 3.5, 8.0 - 6.0 = 2.0 s -> median 2.0 ms. d4pg: 6.0 ms and 1.0 ms. "old" carries no split: left out.
  assert split == {"sbx_td3": {"update_ms_per_frame": 5.0, "rest_ms_per_frame": 2.0},
                   "d4pg": {"update_ms_per_frame": 6.0, "rest_ms_per_frame": 1.0}}
  assert has_table
