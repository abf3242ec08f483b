"""Loads a script of benchmarks/ as a module, once per process (a script's absl flags can be defined only once)."""
import importlib.util
import os
import sys

BENCHMARKS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks")


def load(filename: str, name: str):
  """``benchmarks/<filename>`` as ``sys.modules[name]``, with benchmarks/ on the path while it loads (for its own
  imports of the scripts beside it)."""
  if name not in sys.modules:
    spec = importlib.util.spec_from_file_location(name, os.path.join(BENCHMARKS, filename))
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, BENCHMARKS)
    try:
      spec.loader.exec_module(module)
    finally:
      sys.path.remove(BENCHMARKS)
    sys.modules[name] = module
  return sys.modules[name]
