"""Results are written atomically: ``sweep.write_result`` (a benchmark's JSON and its Markdown table) and no script
or module that opens a file for writing other than through a temporary file and a rename."""
import json
import pathlib
import re

import pytest

from sdpg_control.experiments import sweep

ROOT = pathlib.Path(__file__).resolve().parents[1]
OPEN_FOR_WRITING = re.compile(r"open\(\s*([^,()]+)\s*,\s*\"w")


def test_write_result_writes_the_json_and_the_markdown_beside_it(tmp_path):
  out = tmp_path / "new" / "folder" / "probe.json"
  md = sweep.write_result(str(out), {"rows": [1, 2]}, "| a |\n")
  assert md == str(tmp_path / "new" / "folder" / "probe.md")
  assert json.loads(out.read_text()) == {"rows": [1, 2]}
  assert (tmp_path / "new" / "folder" / "probe.md").read_text() == "| a |\n"
  assert sorted(p.name for p in out.parent.iterdir()) == ["probe.json", "probe.md"]   # no temporary file left


def test_a_result_that_cannot_be_written_leaves_the_previous_one(tmp_path):
  out = tmp_path / "probe.json"
  sweep.write_result(str(out), {"rows": [1]}, "old\n")
  with pytest.raises(TypeError):
    sweep.write_result(str(out), {"rows": {1, 2}}, "new\n")   # a set is not JSON
  assert json.loads(out.read_text()) == {"rows": [1]}
  assert (tmp_path / "probe.md").read_text() == "old\n"
  assert sorted(p.name for p in tmp_path.iterdir()) == ["probe.json", "probe.md"]


def test_every_file_opened_for_writing_is_a_temporary_one():
  """A results file, a CSV or a checkpoint written in place is half a file when a run is killed mid-write; the
  project writes a temporary file and renames it (``sweep.atomic_write``, ``write_result``, the loggers)."""
  offenders, seen = [], 0
  for folder in ("agents", "benchmarks", "launch", "risk", "sdpg_control"):
    for path in sorted((ROOT / folder).rglob("*.py")):
      for match in OPEN_FOR_WRITING.finditer(path.read_text()):
        seen += 1
        if "tmp" not in match.group(1):
          offenders.append(f"{path.relative_to(ROOT)}: open({match.group(1)}, 'w')")
  assert seen >= 5   # the pattern finds the atomic writers themselves
  assert not offenders, offenders
