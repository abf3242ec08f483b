"""Helpers of ``benchmarks/xla_flags_update.py`` without flags: the options' syntax, their process environment, what
XLA compiled (from its dump) and the tables."""
import hashlib
import os
import re

import numpy as np


def parse_options(text: str) -> dict:
  """``"a=;b=--x=1 --y=2"`` -> {"a": "", "b": "--x=1 --y=2"}; an item without '=' or a repeated name is refused."""
  options = {}
  for item in (s.strip() for s in text.split(";") if s.strip()):
    if "=" not in item:
      raise ValueError(f"option {item!r} is not of the form name=flags")
    name, value = (s.strip() for s in item.split("=", 1))
    if not name or name in options:
      raise ValueError(f"option name {name!r} is empty or repeated in {text!r}")
    options[name] = value
  return options


def option_env(extra: str, base_env=None) -> dict:
  """The environment of one option's process: the inherited one with ``extra`` appended to ``XLA_FLAGS``."""
  env = dict(os.environ if base_env is None else base_env)
  env["XLA_FLAGS"] = " ".join(s for s in (env.get("XLA_FLAGS", ""), extra) if s)
  env.setdefault("JAX_PLATFORMS", "cpu")
  return env


def compiled_update(dump_dir: str) -> dict:
  """The optimised HLO of the jitted update in an XLA dump folder: its library fusions by kind and a digest of the
  program without its metadata (the same digest: the same program)."""
  names = sorted(n for n in os.listdir(dump_dir) if n.endswith("jit_update.cpu_after_optimizations.txt"))
  if not names:
    raise FileNotFoundError(f"no jit_update after-optimisation HLO in {dump_dir}")
  with open(os.path.join(dump_dir, names[-1])) as f:
    text = f.read()
  kinds: dict = {}
  for kind in re.findall(r'"kind":"(__[a-z]+_fusion)"', text):
    kinds[kind] = kinds.get(kind, 0) + 1
  program = re.sub(r", metadata=\{[^}]*\}", "", text)
  return {"library_fusions": kinds, "program_digest": hashlib.sha256(program.encode()).hexdigest()[:16]}


def summarise(ms: dict, baseline: str) -> list:
  """ms[agent][option] = per-round ms -> rows with the medians and the per-round ratios to the baseline."""
  rows = []
  for agent, by_option in ms.items():
    base = np.asarray(by_option[baseline])
    for name, values in by_option.items():
      ratios = np.asarray(values) / base
      rows.append({"agent": agent, "option": name, "ms_median": float(np.median(values)),
                   "ms_each_round": [float(v) for v in values], "ratio_median": float(np.median(ratios)),
                   "ratio_min": float(ratios.min()), "ratio_max": float(ratios.max())})
  return rows


def table(rows: list, options: dict, baseline: str) -> str:
  lines = [f"| agent | option | XLA flags | library fusions in the update | the {baseline} program | ms per update "
           f"(median) | time / {baseline} (median, range) |", "|---|---|---|---|---|---|---|"]
  for r in rows:
    fusions = ", ".join(f"{n} {k}" for k, n in sorted(r.get("library_fusions", {}).items())) or "none"
    same = "same" if r.get("same_program_as_" + baseline, True) else "differs"
    lines.append(f"| {r['agent']} | {r['option']} | `{options[r['option']] or '(none)'}` | {fusions} | {same} | "
                 f"{r['ms_median']:.2f} | {r['ratio_median']:.3f}x ({r['ratio_min']:.3f}-{r['ratio_max']:.3f}) |")
  return "\n".join(lines) + "\n"


def program_table(rows: list, options: dict, baseline: str) -> str:
  lines = [f"| agent | option | XLA flags | library fusions in the update | the {baseline} program |", "|---|---|---|---|---|"]
  for r in rows:
    fusions = ", ".join(f"{n} {k}" for k, n in sorted(r["library_fusions"].items())) or "none"
    same = "same" if r["same_program_as_" + baseline] else "differs"
    lines.append(f"| {r['agent']} | {r['option']} | `{options[r['option']] or '(none)'}` | {fusions} | {same} |")
  return "\n".join(lines) + "\n"
