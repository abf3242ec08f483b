"""The recipe update's time under XLA:CPU compiler options, one fresh process per option, alternating, and the ratios.

  python benchmarks/xla_flags_update.py --agents=d4pg,sdpg --rounds=3 \
      --out=benchmarks/results/xla_flags_update.json

XLA reads ``XLA_FLAGS`` once per process, so every option of ``--options`` (``name=flags`` items separated by ``;``,
the first the baseline) runs ``benchmarks/option_update.py --variants='recipe:'`` in its own process with those flags
added to the inherited ``XLA_FLAGS``, pinned to ``--cpu`` (as the sweeps pin their runs). The options alternate
within a round and the round's order rotates; each process reports the median of its ``--repeats`` x ``--updates``
updates (batch 256, walker_walk's spec, random batches). Printed and written: per agent and option the median over
rounds of ms per update and of the per-round ratio to the baseline. Run it on a quiet machine.

Each process also dumps the compiled update (``--xla_dump_to``): reported per option are its library fusions by kind
(``__ynn_fusion``: a dot handed to YNNPACK, ``__xnn_fusion``: to XNNPACK) and whether its optimised program is the
baseline's (a digest of the HLO without metadata); an option whose program is the baseline's is timed in the first
round only (``--time_same`` to time it in every round), since only noise can separate the two.

The default options are the XLA:CPU switches of this jaxlib that could change the update's code: the XNNPACK and
YNNPACK library fusions (on or off, for dots, element-wise work and reductions, XNNPACK's greedy graph fusion), the
fusion emitters, and fast math. (oneDNN for dots, ``--xla_cpu_use_onednn=true
--xla_cpu_experimental_onednn_fusion_type=dot``, dies with SIGILL on this AVX2 AMD EPYC, so it is not among them.)
"""
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

from absl import app, flags

FLAGS = flags.FLAGS
flags.DEFINE_list("agents", ["d4pg", "sdpg"], "Agents (option_update.py's --agent).")
flags.DEFINE_string("options",
                    "default=;"
                    "xnn_dot=--xla_cpu_experimental_xnn_fusion_type=dot;"
                    "xnn_all=--xla_cpu_experimental_xnn_fusion_type=dot,eltwise,reduce;"
                    "xnn_graph=--xla_cpu_experimental_xnn_graph_fusion_mode=XNN_GRAPH_FUSION_MODE_GREEDY;"
                    "no_xnnpack=--xla_cpu_use_xnnpack=false;"
                    "no_ynn_dot=--xla_cpu_experimental_ynn_fusion_type=-dot;"
                    "ynn_individual_dots=--xla_cpu_experimental_ynn_fusion_type=-dot,-eltwise,-reduce;"
                    "ynn_eltwise=--xla_cpu_experimental_ynn_fusion_type=eltwise;"
                    "no_fusion_emitters=--xla_cpu_use_fusion_emitters=false;"
                    "fast_math=--xla_cpu_enable_fast_math=true",
                    "name=XLA flags items separated by ';'; the first is the baseline.")
flags.DEFINE_integer("rounds", 3, "Rounds; every option runs once per round.")
flags.DEFINE_integer("updates", 100, "Timed updates per repeat.")
flags.DEFINE_integer("repeats", 3, "Repeats per process (option_update.py's median).")
flags.DEFINE_bool("programs_only", False, "Compile each option once (one round, one update) and report only its "
                  "program, no time: for a busy machine.")
flags.DEFINE_bool("time_same", False, "Time in every round an option whose compiled update is the baseline's "
                  "program (False: only in the first round).")
flags.DEFINE_integer("cpu", 1, "Core every process is pinned to (taskset); -1: not pinned.")
flags.DEFINE_string("out", "", "Write the results as JSON here (and a .md table beside it).")

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from xla_flags_stats import compiled_update, option_env, parse_options, program_table, summarise, table  # noqa: E402


def time_option(agent: str, extra: str) -> tuple[float, dict]:
  """ms per recipe update of ``agent`` in a fresh process under ``extra`` XLA flags, and :func:`compiled_update`."""
  with tempfile.TemporaryDirectory() as tmp:
    out, dump = os.path.join(tmp, "update.json"), os.path.join(tmp, "dump")
    command = [sys.executable, os.path.join(HERE, "option_update.py"), f"--agent={agent}", "--variants=recipe:",
               f"--updates={FLAGS.updates}", f"--repeats={FLAGS.repeats}", f"--out={out}"]
    if FLAGS.cpu >= 0:
      command = ["taskset", "-c", str(FLAGS.cpu)] + command
    env = option_env(extra)
    env["XLA_FLAGS"] += f" --xla_dump_to={dump}"  # written at compile time, before the timed updates
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    with open(out) as f:
      return float(json.load(f)["rows"][0]["ms_per_update"]), compiled_update(dump)


def compile_options(options: dict) -> list:
  """--programs_only: each agent's compiled update under each option, no timing."""
  rows, base = [], next(iter(options))
  for agent in FLAGS.agents:
    seen = {name: time_option(agent, flags_)[1] for name, flags_ in options.items()}
    for name, program in seen.items():
      rows.append({"agent": agent, "option": name, **program,
                   "same_program_as_" + base: program["program_digest"] == seen[base]["program_digest"]})
  return rows


def main(argv):
  del argv
  options = parse_options(FLAGS.options)
  if FLAGS.programs_only:
    FLAGS.updates, FLAGS.repeats = 1, 1
    rows = compile_options(options)
    text = program_table(rows, options, next(iter(options)))
    print(text)
    if FLAGS.out:
      from sdpg_control.experiments import sweep
      sweep.write_result(FLAGS.out, {"command": "python " + " ".join(sys.argv), "options": options,
                                     "cpu": FLAGS.cpu, "date": time.strftime("%Y-%m-%d"), "rows": rows}, text)
    return
  names, baseline = list(options), next(iter(options))
  ms = {agent: {name: [] for name in names} for agent in FLAGS.agents}
  programs = {agent: {} for agent in FLAGS.agents}
  for k in range(FLAGS.rounds):
    order = names[k % len(names):] + names[:k % len(names)]
    for agent in FLAGS.agents:
      for name in order:
        if k > 0 and not FLAGS.time_same and name != baseline and (
            programs[agent][name]["program_digest"] == programs[agent][baseline]["program_digest"]):
          continue
        t, programs[agent][name] = time_option(agent, options[name])
        ms[agent][name].append(t)
        print(f"round {k + 1} {agent} {name}: {t:.2f} ms, {programs[agent][name]}", flush=True)
  rows = summarise(ms, baseline)
  for row in rows:
    row.update(programs[row["agent"]][row["option"]])
    row["same_program_as_" + baseline] = row["program_digest"] == programs[row["agent"]][baseline]["program_digest"]
  text = table(rows, options, baseline)
  print(text)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out,
        {"command": "python " + " ".join(sys.argv), "platform": platform.platform(), "options": options,
         "inherited_xla_flags": os.environ.get("XLA_FLAGS", ""), "rounds": FLAGS.rounds, "updates": FLAGS.updates,
         "repeats": FLAGS.repeats, "cpu": FLAGS.cpu, "date": time.strftime("%Y-%m-%d"), "rows": rows}, text)


if __name__ == "__main__":
  app.run(main)
