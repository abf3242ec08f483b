"""benchmarks/critic_spread_stats.py (behind critic_spread.py): the critic's spread at a run's end, by hand."""
import math
import os
import subprocess
import sys

import pytest

import benchmark_modules

spread = benchmark_modules.load("critic_spread_stats.py", "critic_spread_stats")


def _learner_csv(folder, rows, z_std=True):
  os.makedirs(folder)
  header = "env_steps,q_mean,q_risk" + (",z_std" if z_std else "")
  with open(os.path.join(folder, "learner.csv"), "w") as f:
    f.write(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")


def test_the_last_rows_by_hand(tmp_path):
  # Last 2 of 3 rows: z_std (0.5 + 1.5) / 2 = 1.0; gaps 150 - 148 = 2 and 151 - 147 = 4, mean 3.
  _learner_csv(tmp_path / "sdpg_cvar", [(1000, 100, 90, 9.0), (2000, 150, 148, 0.5), (3000, 151, 147, 1.5)])
  row = spread.spread_row(str(tmp_path / "sdpg_cvar"), last=2)
  assert row == {"run": "sdpg_cvar", "env_steps": 3000, "z_std": 1.0, "q_gap": 3.0}
  # D4PG logs no z_std: NaN there, shown as "-"; its gap 160 - 140 = 20.
  _learner_csv(tmp_path / "d4pg_cvar", [(3000, 160, 140)], z_std=False)
  d4pg = spread.spread_row(str(tmp_path / "d4pg_cvar"), last=5)
  assert math.isnan(d4pg["z_std"]) and d4pg["q_gap"] == 20.0
  table = spread.spread_markdown([row, d4pg])
  assert "| sdpg_cvar | 3000 | 1.00 | 3.00 |" in table and "| d4pg_cvar | 3000 | - | 20.00 |" in table


def test_an_empty_log_is_refused_by_name(tmp_path):
  os.makedirs(tmp_path / "empty")
  (tmp_path / "empty" / "learner.csv").write_text("env_steps,q_mean,q_risk\n")
  with pytest.raises(ValueError, match="empty/learner.csv has no rows"):
    spread.spread_row(str(tmp_path / "empty"))


def test_the_command_refuses_folders_without_a_log(tmp_path):
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  result = subprocess.run([sys.executable, os.path.join(root, "benchmarks", "critic_spread.py"),
                           f"--workdirs={tmp_path}/nothing*"], capture_output=True, text=True, timeout=120)
  assert result.returncode != 0 and "no run folder with a learner.csv" in result.stderr
