"""Runs a launch script's flag checks for many command lines in one process (a helper of the CLI tests).

  python tests/cli_refusals.py launch/run.py CASES.json > RESULTS.json

CASES.json holds a list of command lines (each a list of flags). Each runs in an empty folder of its own under the
current directory, its flags parsed from their defaults, through the script's ``resolve()``: the function that checks
every flag before ``main`` creates anything. Written: one ``{"code", "stderr", "created"}`` per case, where code is 2
when resolve refused the flags, 1 when absl's flag parsing did (as ``app.run`` exits) and 0 when resolve accepted
them (nothing is trained either way), and created lists what the case's folder holds afterwards. One process instead
of one per case: each process pays the imports and the Control Suite's loading again (about 6 s here).
"""
import contextlib
import importlib.util
import io
import json
import os
import subprocess
import sys

from absl import flags


def run_cases(script: str, cases, folder) -> list:
  """For the tests: each command line of ``cases`` through ``script``'s checks in one subprocess run in ``folder``
  (a pathlib.Path); one ``{"code", "stderr", "created"}`` per case. Raises when the helper itself fails."""
  (folder / "cases.json").write_text(json.dumps(cases))
  env = {**os.environ, "MUJOCO_GL": "disable", "JAX_PLATFORMS": "cpu"}
  result = subprocess.run([sys.executable, os.path.abspath(__file__), script, str(folder / "cases.json")], cwd=folder,
                          env=env, capture_output=True, text=True, timeout=600)
  if result.returncode != 0:
    raise RuntimeError(f"tests/cli_refusals.py failed:\n{result.stderr[-3000:]}")
  return json.loads(result.stdout)


def main(script: str, cases_path: str) -> None:
  script = os.path.abspath(script)
  with open(cases_path) as f:
    cases = json.load(f)
  sys.path.insert(0, os.path.dirname(os.path.dirname(script)))  # the repository root, as a launched script has it
  module_spec = importlib.util.spec_from_file_location("cli_under_test", script)
  module = importlib.util.module_from_spec(module_spec)
  module_spec.loader.exec_module(module)  # defines the script's flags; its main does not run
  root, results = os.getcwd(), []
  for i, args in enumerate(cases):
    folder = os.path.join(root, f"case_{i}")
    os.makedirs(folder)
    os.chdir(folder)
    module.FLAGS.unparse_flags()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
      try:
        module.FLAGS([script, *args])
        module.resolve()
        code = 0
      except SystemExit as e:
        code = e.code
      except flags.Error as e:
        print(f"FATAL Flags parsing error: {e}", file=sys.stderr)
        code = 1
    os.chdir(root)
    results.append({"code": code, "stderr": err.getvalue(), "created": sorted(os.listdir(folder))})
  json.dump(results, sys.stdout)


if __name__ == "__main__":
  main(*sys.argv[1:])
