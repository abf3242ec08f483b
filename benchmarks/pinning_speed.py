"""Two training processes side by side, as the sweeps run them: XLA's threads free, or each process pinned to a core.

  python benchmarks/pinning_speed.py --agents=d4pg --rounds=3 --out=benchmarks/results/pinning_speed.json

The sweeps run one process per core with ``sweep.SINGLE_THREAD_ENV``. Its ``--xla_cpu_multi_thread_eigen=false``
does not keep today's XLA CPU runtime on one thread (a jitted 1024^3 matmul loop keeps 5 threads busy with or
without it, ``threads_busy`` below), so two processes on two cores share every core. Pinning a process to one core
(``os.sched_setaffinity`` before XLA starts: jax sizes its thread pool by the process's CPU affinity) is the way jax's
maintainers give to bound it (jax-ml/jax#1539). Each round runs ``--copies`` copies of ``benchmarks/loop_speed.py``
(the recipe, 1 update per frame, walker_walk) at once, unpinned and pinned to cores 0, 1, ..., the order alternating
between rounds; per arm: each copy's frames/s and their sum. Run it on a quiet machine.
"""
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

from absl import app, flags
import numpy as np

FLAGS = flags.FLAGS
flags.DEFINE_list("agents", ["d4pg"], "Agents (one pair of runs per agent, arm and round).")
flags.DEFINE_integer("copies", 2, "Processes at once (one per core when pinned).")
flags.DEFINE_integer("rounds", 3, "Rounds; the arms alternate their order between rounds.")
flags.DEFINE_integer("warmup", 1500, "loop_speed.py's --warmup.")
flags.DEFINE_integer("steps", 2000, "loop_speed.py's --steps.")
flags.DEFINE_string("out", "", "Write the results as JSON here (and a .md table beside it).")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def threads_busy(pinned_core=None, seconds: float = 4.0) -> int:
  """Threads of a fresh process that spend over 5% of ``seconds`` on the CPU while it runs a jitted 1024^3 matmul
  loop (with the sweep's environment, pinned to ``pinned_core`` or not)."""
  from sdpg_control.experiments import sweep
  code = ("import glob, os, time\n"
          + (f"os.sched_setaffinity(0, {{{pinned_core}}})\n" if pinned_core is not None else "")
          + "import jax, jax.numpy as jnp\n"
          "x = jnp.ones((1024, 1024)); f = jax.jit(lambda x: (x @ x).sum()); f(x).block_until_ready()\n"
          f"t = time.time()\nwhile time.time() - t < {seconds}: f(x).block_until_ready()\n"
          "ticks = os.sysconf('SC_CLK_TCK')\n"
          "busy = [int(open(p).read().rsplit(')', 1)[1].split()[11]) / ticks\n"
          "        for p in glob.glob(f'/proc/{os.getpid()}/task/*/stat')]\n"
          f"print(sum(b > 0.05 * {seconds} for b in busy))\n")
  out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                       env={**os.environ, **sweep.SINGLE_THREAD_ENV})
  return int(out.stdout.strip().splitlines()[-1])


def pair(agent: str, pinned: bool, work: str) -> list[float]:
  """Frames/s of ``--copies`` loop_speed.py processes started together."""
  from sdpg_control.experiments import sweep
  procs, outs = [], []
  for i in range(FLAGS.copies):
    out = os.path.join(work, f"{agent}_{'pinned' if pinned else 'free'}_{i}_{time.monotonic_ns()}.json")
    command = [sys.executable, os.path.join(ROOT, "benchmarks/loop_speed.py"), f"--agents={agent}",
               "--preset=control", "--updates_per_frame=1", f"--warmup={FLAGS.warmup}", f"--steps={FLAGS.steps}",
               f"--out={out}"]
    core = i % os.cpu_count()
    procs.append(subprocess.Popen(command, env={**os.environ, **sweep.SINGLE_THREAD_ENV}, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL,
                                  preexec_fn=(lambda c=core: os.sched_setaffinity(0, {c})) if pinned else None))
    outs.append(out)
  for proc in procs:
    if proc.wait() != 0:
      raise RuntimeError(f"loop_speed.py failed (exit {proc.returncode}); rerun it alone to see why")
  return [json.load(open(out))["results"][0]["env_steps_per_second"] for out in outs]


def main(argv):
  del argv
  work = tempfile.mkdtemp(prefix="pinning_speed_")
  threads = {"free": threads_busy(None), "pinned": threads_busy(0)}
  print(f"threads busy in a matmul loop with sweep.SINGLE_THREAD_ENV: {threads}", flush=True)
  rows = []
  for round_ in range(FLAGS.rounds):
    for agent in FLAGS.agents:
      for pinned in ((False, True) if round_ % 2 == 0 else (True, False)):
        fps = pair(agent, pinned, work)
        rows.append({"round": round_, "agent": agent, "pinned": pinned, "frames_per_second": fps,
                     "total": float(sum(fps))})
        print(f"round {round_}: {agent} {'pinned' if pinned else 'free'}: "
              f"{', '.join(f'{x:.1f}' for x in fps)} frames/s (sum {sum(fps):.1f})", flush=True)
  lines = ["| agent | free: sum of frames/s, median (range) | pinned | pinned / free per round |", "|---|---|---|---|"]
  summary = {}
  for agent in FLAGS.agents:
    free = [r["total"] for r in rows if r["agent"] == agent and not r["pinned"]]
    pin = [r["total"] for r in rows if r["agent"] == agent and r["pinned"]]
    ratios = [p / f for p, f in zip(pin, free)]
    summary[agent] = {"free": free, "pinned": pin, "ratios": ratios, "median_ratio": float(np.median(ratios))}
    lines.append(f"| {agent} | {np.median(free):.1f} ({min(free):.1f}-{max(free):.1f}) | {np.median(pin):.1f} "
                 f"({min(pin):.1f}-{max(pin):.1f}) | {np.median(ratios):.2f}x ({', '.join(f'{r:.2f}' for r in ratios)}) |")
  text = "\n".join(lines) + "\n"
  print(text)
  if FLAGS.out:
    import jax
    from sdpg_control.experiments import sweep
    command = "python " + " ".join(sys.argv)
    sweep.write_result(FLAGS.out, {"command": command, "threads_busy": threads, "rows": rows,
                                   "summary": summary, "copies": FLAGS.copies,
                                   "machine": f"{platform.machine()}, {os.cpu_count()} CPUs",
                                   "jax": jax.__version__, "date": time.strftime("%Y-%m-%d")},
                       f"Command: `{command}` ({FLAGS.copies} processes at once; threads busy in a matmul loop: "
                       f"{threads})\n\n" + text)


if __name__ == "__main__":
  app.run(main)
