"""The benchmark scripts that tests load into one process (``benchmark_modules.load``) define distinct absl flags.

absl refuses a flag name defined twice in a process, so two loaded scripts (or the scripts beside them that they
import) sharing a flag name make whichever test loads the second fail, depending on the order tests run in.
"""
import collections
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
DEFINE = re.compile(r"flags\.DEFINE_\w+\(\s*\"(\w+)\"")
LOADED = re.compile(r"benchmark_modules\.load\(\s*\"(\w+\.py)\"")
SIBLING = re.compile(r"^\s*(?:import|from)\s+(\w+)", re.MULTILINE)


def scripts_with_siblings(names):
  """The scripts ``names`` and, recursively, the benchmarks/ modules they import."""
  seen, todo = set(), list(names)
  while todo:
    name = todo.pop()
    if name in seen or not (BENCHMARKS / name).exists():
      continue
    seen.add(name)
    todo += [f"{m}.py" for m in SIBLING.findall((BENCHMARKS / name).read_text())]
  return seen


def test_flag_names_are_found():
  assert DEFINE.findall('flags.DEFINE_list("agents", [], "x")\nflags.DEFINE_integer(\n    "steps", 1, "y")') == [
      "agents", "steps"]


def test_loaded_benchmark_scripts_define_distinct_flags():
  loaded = {m for test in ROOT.glob("tests/*.py") for m in LOADED.findall(test.read_text())}
  assert loaded, "no benchmark script is loaded by the tests: the pattern no longer matches"
  owners = collections.defaultdict(list)
  for script in sorted(scripts_with_siblings(loaded)):
    for flag in DEFINE.findall((BENCHMARKS / script).read_text()):
      owners[flag].append(script)
  clashes = {flag: files for flag, files in owners.items() if len(files) > 1}
  assert not clashes, f"flags defined by more than one loaded script: {clashes}"
