"""Pure functions behind benchmarks/categorical_tail.py, critic_tails.py and critic_tail_by_speed.py (no flags, so
tests import them): the CVaR artefact of a categorical support, a run's critic tail against Monte-Carlo, a
runner critic's tail by speed, and how far a sample critic's generator bends its noise."""
import functools
import glob
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import rlax

from penalty_rules import forward_speed  # benchmarks/ is on sys.path: a script's, or benchmark_modules.load's


def parse_support(text: str) -> np.ndarray:
  """``'vmin:vmax:num_atoms'`` -> the atoms [num_atoms]; a clear ValueError for anything else."""
  parts = text.split(":")
  try:
    vmin, vmax, k = float(parts[0]), float(parts[1]), int(parts[2])
    if len(parts) != 3:
      raise ValueError
  except (ValueError, IndexError):
    raise ValueError(f"support {text!r}: expected vmin:vmax:num_atoms, e.g. -150:250:51") from None
  if not vmin < vmax or k < 2:
    raise ValueError(f"support {text!r}: needs vmin < vmax and at least 2 atoms")
  return np.linspace(vmin, vmax, k)


def fixed_point(atoms: np.ndarray, value: float, discount: float, n_step: int, iterations: int) -> np.ndarray:
  """Probabilities [K] of the fixed point of ``p <- Pi(R + gamma^n z, p)`` for a constant reward r with
  ``r / (1 - gamma) = value`` (so the true return is the Dirac at ``value``); Pi is rlax's L2 projection."""
  gamma_n = discount ** n_step
  r_n = value * (1.0 - gamma_n)  # the n-step reward sum of a constant reward whose return is `value`
  atoms = jnp.asarray(atoms, jnp.float32)
  p = jnp.zeros(atoms.shape).at[jnp.argmin(jnp.abs(atoms - value))].set(1.0)
  return np.asarray(_iterate(atoms, p, jnp.float32(r_n), jnp.float32(gamma_n), iterations), np.float64)


@functools.partial(jax.jit, static_argnums=4)
def _iterate(atoms, p, r_n, gamma_n, iterations):
  step = lambda _, p: rlax.categorical_l2_project(r_n + gamma_n * atoms, p, atoms)
  return jax.lax.fori_loop(0, iterations, step, p)


def artefact(atoms: np.ndarray, values: np.ndarray, measure, discount: float, n_step: int,
             iterations: int) -> dict:
  """For each true value: the fixed point's mean and its measure; the gap mean - measure [V]."""
  means, risks = [], []
  for v in values:
    p = fixed_point(atoms, float(v), discount, n_step, iterations)
    means.append(float(p @ atoms))
    risks.append(float(measure.from_categorical(np.asarray(p, np.float32), np.asarray(atoms, np.float32))))
  means, risks = np.array(means), np.array(risks)
  return {"values": [float(v) for v in values], "mean": means.tolist(), "risk": risks.tolist(),
          "gap": (means - risks).tolist()}


def approach(atoms: np.ndarray, rewards, goal_value: float, discount: float, n_step: int, iterations: int) -> list:
  """Projected n-step targets along a deterministic chain: states s_0 .. s_{K-1} earn ``rewards`` [K], then s_K
  holds forever with a constant reward whose return is ``goal_value``. The probabilities [K + 1, num_atoms] of each
  state's distribution when every state's target ``R + gamma^n z`` (of s_{k+n}, s_K past the end) is projected
  (rlax's L2 projection), the goal's being ``fixed_point``. Nothing is random: every true return is a Dirac."""
  atoms32 = jnp.asarray(atoms, jnp.float32)
  gamma_n = discount ** n_step
  goal = fixed_point(atoms, goal_value, discount, n_step, iterations)
  r_goal = goal_value * (1.0 - discount)
  k_last = len(rewards)
  r = np.concatenate([np.asarray(rewards, np.float64), np.full(n_step, r_goal)])
  probs = [None] * k_last + [goal]
  for k in range(k_last - 1, -1, -1):
    r_n = float(sum(discount ** i * r[k + i] for i in range(n_step)))
    p_next = probs[min(k + n_step, k_last)]
    probs[k] = np.asarray(_project(atoms32, jnp.asarray(p_next, jnp.float32), jnp.float32(r_n),
                                   jnp.float32(gamma_n)), np.float64)
  return probs


@jax.jit
def _project(atoms, p, r_n, gamma_n):
  return rlax.categorical_l2_project(r_n + gamma_n * atoms, p, atoms)


def true_values(rewards, goal_value: float, discount: float) -> np.ndarray:
  """The chain's returns [K + 1] of ``approach``: V_K = goal_value, V_k = r_k + gamma V_{k+1}."""
  v = [float(goal_value)]
  for r_k in reversed(list(rewards)):
    v.append(float(r_k) + discount * v[-1])
  return np.array(v[::-1])


def chain_start(atoms, rewards, goal_value, discount, n_step, iterations) -> dict:
  """The start state s_0 of ``approach``'s chain: its true return, the projected distribution's mean and CVaR-0.1."""
  import risk
  probs = approach(atoms, rewards, goal_value, discount, n_step, iterations)[0]
  cvar = risk.parse("cvar0.1").from_categorical(np.asarray(probs, np.float32), np.asarray(atoms, np.float32))
  return {"true": float(true_values(rewards, goal_value, discount)[0]), "mean": float(probs @ atoms),
          "cvar": float(cvar)}


def slip_free_rewards(episodes, penalty: float, repeat: int):
  """The mean reward of each agent step [T] over the episodes [E][T * repeat frames] that never pay ``penalty``, and
  how many those are; (None, 0) when every episode does. Frames are summed per agent step (the action repeat)."""
  clean = [np.asarray(r, np.float64).reshape(-1, repeat).sum(axis=1) for r in episodes
           if not np.any(np.asarray(r) == penalty)]
  return (np.mean(clean, axis=0) if clean else None), len(clean)


def tail_row(workdir: str) -> dict:
  """One run's row: the critic's mean and CVaR-0.1 at the start states against Monte-Carlo's, and their errors."""
  path = os.path.join(workdir, "evaluation", "report.json")
  try:
    with open(path) as f:
      report = json.load(f)
    critic = report["critic"]
    row = {"run": os.path.basename(os.path.normpath(workdir)), "agent": report["agent"], "risk": report["risk"],
           "atoms": critic.get("atoms"), "samples_per_state": critic.get("samples_per_state"),
           "predicted_mean": float(critic["predicted_mean"]),
           "monte_carlo_mean": float(critic["monte_carlo_bootstrapped_mean"]),
           "predicted_cvar": float(critic["predicted_cvar0.1"]),
           "predicted_pooled_cvar": float(critic.get("predicted_pooled_cvar0.1", float("nan"))),
           "monte_carlo_cvar": float(critic["monte_carlo_bootstrapped_cvar0.1"])}
  except (OSError, ValueError, KeyError, TypeError) as e:
    raise ValueError(f"{path}: not an evaluation report with the critic's CVaR-0.1 ({type(e).__name__}: {e})") from None
  pooled = row["predicted_pooled_cvar"]
  row["pooled"] = pooled == pooled   # False: only the per-state mean is in the report (an upper bound, above)
  row["cvar_error"] = (pooled if row["pooled"] else row["predicted_cvar"]) - row["monte_carlo_cvar"]
  row["mean_error"] = row["predicted_mean"] - row["monte_carlo_mean"]
  return row


def expand(patterns) -> list:
  """Run folders from folders and glob patterns, sorted, each once; ValueError naming a pattern that matches none."""
  found = []
  for pattern in patterns:
    matches = sorted(p for p in glob.glob(pattern) if os.path.isdir(p))
    if not matches:
      raise ValueError(f"--workdirs: {pattern!r} matches no run folder")
    found.extend(m for m in matches if m not in found)
  return found


def summary(rows) -> list:
  """Per (agent, atoms / samples): runs, the CVaR-0.1 error's range and mean, and the gap mean - CVaR-0.1 of the
  critic (pooled, or its per-state bound) and of the Monte-Carlo returns, each as (low, high)."""
  out = []
  for key in sorted({(r["agent"], r["atoms"] or 0, r["samples_per_state"] or 0) for r in rows}):
    group = [r for r in rows if (r["agent"], r["atoms"] or 0, r["samples_per_state"] or 0) == key]
    errors = [r["cvar_error"] for r in group]
    critic_gap = [r["predicted_mean"] - (r["predicted_pooled_cvar"] if r["pooled"] else r["predicted_cvar"])
                  for r in group]
    mc_gap = [r["monte_carlo_mean"] - r["monte_carlo_cvar"] for r in group]
    out.append({"agent": key[0], "size": f"{key[1]} atoms" if key[1] else f"{key[2]} samples", "runs": len(group),
                "cvar_error": (min(errors), max(errors)), "cvar_error_mean": sum(errors) / len(errors),
                "critic_gap": (min(critic_gap), max(critic_gap)), "monte_carlo_gap": (min(mc_gap), max(mc_gap))})
  return out


def markdown(rows) -> str:
  lines = ["| run | atoms / samples per state | critic mean | Monte-Carlo mean | critic CVaR-0.1 (pooled) | "
           "Monte-Carlo CVaR-0.1 | "
           "CVaR-0.1 error | mean error |", "|---|---|---|---|---|---|---|---|"]
  for r in rows:
    pooled = f"{r['predicted_pooled_cvar']:.2f}" if r["pooled"] else f"<= {r['predicted_cvar']:.2f}"
    error = f"{r['cvar_error']:+.2f}" if r["pooled"] else f"<= {r['cvar_error']:+.2f}"
    size = f"{r['atoms']} atoms" if r["atoms"] else f"{r['samples_per_state']} samples"
    lines.append(f"| {r['run']} | {size} | {r['predicted_mean']:.2f} | {r['monte_carlo_mean']:.2f} | {pooled} | "
                 f"{r['monte_carlo_cvar']:.2f} | {error} | {r['mean_error']:+.2f} |")
  lines += ["", "| agent | atoms / samples per state | runs | CVaR-0.1 error (mean) | critic gap mean - CVaR-0.1 | "
            "Monte-Carlo gap |", "|---|---|---|---|---|---|"]
  for g in summary(rows):
    lines.append(f"| {g['agent']} | {g['size']} | {g['runs']} | {g['cvar_error'][0]:+.2f}..{g['cvar_error'][1]:+.2f} "
                 f"({g['cvar_error_mean']:+.2f}) | {g['critic_gap'][0]:.2f}-{g['critic_gap'][1]:.2f} | "
                 f"{g['monte_carlo_gap'][0]:.2f}-{g['monte_carlo_gap'][1]:.2f} |")
  return "\n".join(lines) + ("\n\n(start states of the evaluation episodes; Monte-Carlo: the discounted returns "
                             "with the critic's value past the time limit added; `<=`: the report has only the mean "
                             "over states of each state's CVaR, an upper bound of the pooled one)\n")


def tail_by_bin(x: np.ndarray, mean: np.ndarray, risk: np.ndarray, edges) -> list:
  """The critic's mean and risk measure at visited states, grouped by a recorded quantity ``x`` (e.g. the runner's
  speed): x, mean, risk [N]; ``edges`` ascending [E] -> one row per bin [edges[i], edges[i + 1]) that has states:
  ``low``, ``high``, ``states``, ``mean``, ``risk`` and ``gap`` (mean - risk), each averaged over the bin's states."""
  x, mean, risk = (np.asarray(v, np.float64) for v in (x, mean, risk))
  rows = []
  for low, high in zip(edges[:-1], edges[1:]):
    inside = (x >= low) & (x < high)
    if inside.any():
      m, r = float(mean[inside].mean()), float(risk[inside].mean())
      rows.append({"low": float(low), "high": float(high), "states": int(inside.sum()), "mean": m, "risk": r,
                   "gap": m - r})
  return rows


def visited(env, policy, params, episodes, repeat, read=None):
  """A policy's states over ``episodes`` episodes: observations [N, O] and actions [N, A] of every agent step and, with
  ``read(physics) -> float``, its reading [N] after each agent step's last frame (None without);
  ``policy(params, key, o) -> a``."""
  import jax
  observations, actions, readings = [], [], []
  key = jax.random.PRNGKey(0)
  for _ in range(episodes):
    timestep = env.reset()
    while not timestep.last():
      action = np.asarray(policy(params, key, timestep.observation))
      observations.append(np.asarray(timestep.observation))
      actions.append(action)
      for _ in range(repeat):
        timestep = env.step(action)
        if timestep.last():
          break
      if read is not None:
        readings.append(read(env.physics))
  return np.stack(observations), np.stack(actions), (np.array(readings) if read is not None else None)


def visited_with_speed(env, policy, params, episodes, repeat):
  """:func:`visited` on a runner task, reading the forward speed (``penalty_rules.forward_speed``): o [N, O],
  a [N, A], speed [N]."""
  return visited(env, policy, params, episodes, repeat, read=forward_speed)


def load_run(workdir: str, seed: int, tasks=None):
  """A run folder's latest checkpoint, with an environment (seeded ``seed``) of its own task or of ``tasks[its task]``
  (e.g. the plain task of a risky one): (saved config, builder, env, spec, learner, checkpoint path). ValueError
  (naming the run, its task and the ones allowed) when ``tasks`` is given and lacks the run's task;
  ``runs.RunFolderError`` for a bad folder."""
  from agents import runs
  from sdpg_control import envs, specs
  saved, _, builder = runs.read(workdir or "")
  task = saved["experiment"]["task"]
  if tasks is not None and task not in tasks:
    raise ValueError(f"{workdir!r} was trained on {task!r}; this script reads runs of {', '.join(tasks)}")
  env = envs.make_environment(tasks[task] if tasks is not None else task, seed)
  spec = specs.make_environment_spec(env)
  learner, checkpoint = runs.restore(workdir, builder, spec, runs.measure(saved))
  return saved, builder, env, spec, learner, checkpoint


def noise_grid(levels: int, dim: int, seed: int = 0) -> np.ndarray:
  """Generator noise to read a sample critic's whole distribution with: [levels, dim]. For scalar noise the standard
  normal's quantiles at the midpoints (2i - 1) / (2 levels), i = 1..levels (so the sorted samples are the
  generator's quantile function on a regular grid); for dim > 1, ``levels`` standard-normal draws."""
  if dim == 1:
    taus = (np.arange(levels) + 0.5) / levels
    return np.asarray(jax.scipy.special.ndtri(jnp.asarray(taus, jnp.float32)), np.float64)[:, None]
  return np.random.default_rng(seed).standard_normal((levels, dim))


def affine_share(q: np.ndarray, z: np.ndarray) -> float:
  """The share of a generator's sample variance an affine map of its noise explains: q [N, d], z [N] -> R^2 of the
  least-squares fit z ~ c + q w. 1: the generator only shifts and scales its noise (for q ~ N(0, I) its return
  distribution is a normal, symmetric, with no heavier lower tail); lower: it bends the noise."""
  q, z = np.asarray(q, np.float64), np.asarray(z, np.float64)
  x = np.concatenate([np.ones((len(z), 1)), q.reshape(len(z), -1)], axis=1)
  coef, *_ = np.linalg.lstsq(x, z, rcond=None)
  variance = z.var()
  return float(1.0 - (z - x @ coef).var() / variance) if variance > 0 else 1.0


def generator_rows(step: int, q: np.ndarray, z: np.ndarray, num_critics: int, alpha: float) -> list:
  """One state's numbers per generator: q [L, d] the noise grid, z [K L] (generator k's samples in columns k L ..
  (k + 1) L - 1). Each row: ``step``, ``generator``, ``affine_share``, ``mean``, ``std``, ``q_0.01``, ``q_0.5`` and
  ``cvar`` (the mean of the lowest round(alpha L) samples)."""
  levels, rows = len(q), []
  for k in range(num_critics):
    z_k = np.asarray(z[k * levels:(k + 1) * levels], np.float64)    # in noise order: the fit needs it
    z_sorted = np.sort(z_k)
    rows.append({"step": int(step), "generator": k, "affine_share": affine_share(q, z_k), "mean": float(z_k.mean()),
                 "std": float(z_k.std()), "q_0.01": float(np.quantile(z_sorted, 0.01)),
                 "q_0.5": float(np.quantile(z_sorted, 0.5)),
                 "cvar": float(z_sorted[:max(1, int(round(alpha * levels)))].mean())})
  return rows
