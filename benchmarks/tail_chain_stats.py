"""Helpers of ``benchmarks/tail_chain.py`` without flags: a one-state chain with a rare penalty, its n-step
transitions and its true return distribution.

The chain is a mass held at one place of the cliff: every frame pays ``reward`` or, with probability ``p``, the
``penalty`` instead (the draw neither moves nor ends anything); an agent step is ``frames`` frames (the action
repeat), discounted by ``gamma`` per agent step, forever.
"""
from typing import NamedTuple

import numpy as np


class Chain(NamedTuple):
  reward: float     # per frame, without a slip
  penalty: float    # the reward of a frame that slips
  p: float          # slip probability per frame
  frames: int       # frames per agent step (action repeat)
  gamma: float      # discount per agent step

  def mean(self) -> float:
    """Expected discounted return: ``frames (reward (1 - p) + penalty p) / (1 - gamma)``."""
    return self.frames * (self.reward * (1.0 - self.p) + self.penalty * self.p) / (1.0 - self.gamma)


def step_rewards(chain: Chain, rng: np.random.Generator, shape) -> np.ndarray:
  """Rewards of agent steps [*shape]: the sum over ``frames`` frames, each slipping independently."""
  slips = rng.random(tuple(shape) + (chain.frames,)) < chain.p
  return np.where(slips, chain.penalty, chain.reward).sum(axis=-1)


def n_step_batch(chain: Chain, rng: np.random.Generator, batch: int, n: int):
  """(reward [B], discount [B]) of n-step transitions: ``sum_k gamma^k r_k`` over n agent steps and ``gamma^n``."""
  r = step_rewards(chain, rng, (batch, n))
  return (r @ chain.gamma ** np.arange(n)).astype(np.float32), np.full(batch, chain.gamma ** n, np.float32)


def true_returns(chain: Chain, rng: np.random.Generator, episodes: int, horizon: int) -> np.ndarray:
  """Monte-Carlo discounted returns [episodes] over ``horizon`` agent steps, the rest (weight gamma^horizon) at its
  mean, so the draws are unbiased for the infinite chain's distribution up to the rest's spread."""
  weights = chain.gamma ** np.arange(horizon)
  returns = np.empty(episodes)
  for start in range(0, episodes, 1000):
    r = step_rewards(chain, rng, (min(1000, episodes - start), horizon))
    returns[start:start + len(r)] = r @ weights
  return returns + chain.gamma ** horizon * chain.mean()


def cvar(values: np.ndarray, alpha: float) -> float:
  """Mean of the lowest ``ceil(alpha N)`` values (equal weights)."""
  v = np.sort(np.asarray(values, np.float64))
  return float(v[:max(1, int(np.ceil(alpha * len(v))))].mean())


def chain_at(x: float, frames: int, gamma: float) -> Chain:
  """The chain of a mass held still at x on ``point_mass_cliff_steep`` (``sdpg_control.envs.risky``)."""
  reward = float(np.clip((x + 0.25) / 0.53, 0.0, 1.0))
  p = 0.01 * float(np.clip((x - 0.10) / 0.18, 0.0, 1.0)) ** 2
  return Chain(reward=reward, penalty=-30.0, p=p, frames=frames, gamma=gamma)


def parse_chain(text: str, frames: int, gamma: float) -> Chain:
  """``"reward:p:penalty"`` (per frame, e.g. ``0.415:0.0017:-80``: a runner holding 4.15 m/s on
  ``cheetah_run_graded``) as a Chain; ValueError naming the text and the form otherwise."""
  try:
    reward, p, penalty = (float(x) for x in text.split(":"))
  except ValueError:
    raise ValueError(f"chain {text!r} is not reward:p:penalty (three numbers, e.g. 0.415:0.0017:-80)") from None
  if not 0.0 <= p <= 1.0:
    raise ValueError(f"chain {text!r}: p = {p:g} is not a probability in [0, 1]")
  return Chain(reward=reward, penalty=penalty, p=p, frames=frames, gamma=gamma)


def n_step_reward_law(chain: Chain, n: int):
  """The exact law of the n-step discounted reward ``sum_k gamma^k r_k``: (values [V], probabilities [V]).

  Each agent step pays ``frames reward - s (reward - penalty)`` for s ~ Binomial(frames, p) slips, independently."""
  from math import comb
  s = np.arange(chain.frames + 1)
  step_values = chain.frames * chain.reward - s * (chain.reward - chain.penalty)
  step_probs = np.array([comb(chain.frames, int(k)) * chain.p ** k * (1 - chain.p) ** (chain.frames - k) for k in s])
  values, probs = np.zeros(1), np.ones(1)
  for k in range(n):
    values = (values[:, None] + chain.gamma ** k * step_values[None, :]).ravel()
    probs = (probs[:, None] * step_probs[None, :]).ravel()
  order = np.argsort(values, kind="stable")
  return values[order], probs[order]


def law_cvar(values, probs, alpha: float) -> float:
  """CVaR-alpha of a discrete law, values [V] ascending with probabilities [V] (the atom that crosses alpha counted in
  part): the risk package's categorical CVaR (``risk.RiskMeasure.from_categorical``), as D4PG's actor reads it."""
  import risk
  return float(risk.parse(f"cvar{alpha}").from_categorical(np.asarray(probs), np.asarray(values)))


def huber_quantiles(x, w, taus, kappa: float) -> np.ndarray:
  """For each level of ``taus`` [T]: argmin_theta sum_v w_v |tau - 1{x_v < theta}| L_kappa(x_v - theta), the
  tau-quantile of (x, w) for kappa = 0 and its Huber-quantile for kappa > 0 (the minimiser of the quantile Huber loss
  SDPG's samples are trained with): [T].

  kappa = 0: the smallest x whose cumulative weight reaches tau. kappa > 0: the root in theta of the loss's
  derivative ``sum w |tau - 1{u < 0}| clip(u, -kappa, kappa)``, u = x - theta (decreasing in theta), by bisection."""
  x, w, taus = np.asarray(x, np.float64), np.asarray(w, np.float64), np.asarray(taus, np.float64)
  order = np.argsort(x, kind="stable")
  x, w = x[order], w[order] / w.sum()
  if kappa == 0.0:
    return x[np.minimum(np.searchsorted(np.cumsum(w), taus - 1e-12), len(x) - 1)]
  lo, hi = np.full(taus.shape, x[0]), np.full(taus.shape, x[-1])
  for _ in range(60):
    theta = 0.5 * (lo + hi)
    u = x[None, :] - theta[:, None]                                          # [T, V]
    grad = np.sum(w * np.abs(taus[:, None] - (u < 0)) * np.clip(u, -kappa, kappa), axis=1)
    lo, hi = np.where(grad > 0, theta, lo), np.where(grad > 0, hi, theta)
  return 0.5 * (lo + hi)


def sample_fixed_point(chain: Chain, n_step: int, num_samples: int, kappa: float = 0.0, z0=None,
                       iters: int = 5000, tol: float = 1e-6) -> np.ndarray:
  """The fixed point [num_samples] of SDPG's projected distributional Bellman operator on the chain.

  The critic's n equally weighted samples sit at the levels ``tau_i = (2i - 1) / (2n)`` of their ranks; one step of
  the operator forms the target law ``R + gamma^n Z`` (R the n-step reward, :func:`n_step_reward_law`; Z the
  current samples) and moves each sample to the (Huber-)quantile of that law at its level (the minimiser of the
  loss), iterated from ``z0`` (default: every sample at the no-slip value) until no sample moves by ``tol``."""
  r_values, r_probs = n_step_reward_law(chain, n_step)
  taus = (2.0 * np.arange(1, num_samples + 1) - 1.0) / (2.0 * num_samples)
  z0 = np.full(num_samples, chain.frames * chain.reward / (1.0 - chain.gamma)) if z0 is None else z0
  return _projected_fixed_point(r_values, r_probs, chain.gamma ** n_step, taus, kappa, z0, iters, tol)


def _projected_fixed_point(r_values, r_probs, discount: float, taus, kappa: float, z0, iters: int, tol: float):
  """Iterates ``z <- (Huber-)quantiles at taus of R + discount Z`` (R: values with probabilities; Z: the current
  values of z, equally likely) from z0 until no value moves by ``tol``: [len(taus)] ascending."""
  z = np.sort(np.asarray(z0, np.float64))
  w = np.repeat(r_probs, len(taus)) / len(taus)
  for _ in range(iters):
    new = huber_quantiles((r_values[:, None] + discount * z[None, :]).ravel(), w, taus, kappa)
    done = np.max(np.abs(new - z)) < tol
    z = new
    if done:
      break
  return np.sort(z)


def generator_levels(u, num_samples: int, levels: str) -> np.ndarray:
  """The level the loss regresses a generator's output at noise level u = Phi(q) at, on average: ``u`` itself
  (``quantile_levels="noise"``) or, under the paper's rank levels, the mean of ``tau_hat`` over the rank such a
  sample takes among n random ones, ``1/(2n) + (1 - 1/n) u`` (its rank is 1 + Binomial(n - 1, u))."""
  u = np.asarray(u, np.float64)
  if levels == "noise":
    return u
  if levels == "rank":
    return 1.0 / (2 * num_samples) + (1.0 - 1.0 / num_samples) * u
  raise ValueError(f"levels must be 'rank' or 'noise', got {levels!r}")


def generator_fixed_point(chain: Chain, n_step: int, num_samples: int, levels: str, kappa: float = 0.0,
                          bootstrap: bool = True, grid: int = 1000, iters: int = 5000, tol: float = 1e-6) -> np.ndarray:
  """The law a flexible generator G(q) converges to on the chain: its quantile function at the grid's noise levels
  u_k = (k + 1/2) / grid, [grid] ascending.

  The loss's derivative is linear in the level, so the mixture over the ranks a sample at u takes is minimised by
  the (Huber-)quantile of the target at the mean level (:func:`generator_levels`). Each step forms the target law
  ``R + gamma^n Z`` (``bootstrap=False``: R alone, one step) and moves G(u_k) there, from G = the no-slip value,
  until nothing moves by ``tol``. "noise" converges to the true law; "rank" to one that lacks the mass below level
  1/(2n) at each end."""
  r_values, r_probs = n_step_reward_law(chain, n_step)
  keep = r_probs > 1e-15                                   # combinations of many slips: below float64's resolution
  r_values, r_probs = r_values[keep], r_probs[keep] / r_probs[keep].sum()
  u = (np.arange(grid) + 0.5) / grid
  taus = generator_levels(u, num_samples, levels)
  if not bootstrap:
    return np.sort(huber_quantiles(r_values, r_probs, taus, kappa))
  z0 = np.full(grid, chain.frames * chain.reward / (1.0 - chain.gamma))
  return _projected_fixed_point(r_values, r_probs, chain.gamma ** n_step, taus, kappa, z0, iters, tol)


def measure_key(spec: str) -> str:
  """A risk measure's column name in the fixed-point rows: ``cvar0.1`` -> ``cvar_0.1``, ``wang-0.75`` ->
  ``wang_-0.75``, ``neutral`` -> ``neutral`` (the name, then its parameter after an underscore)."""
  name = spec.rstrip("-.0123456789")
  return f"{name}_{spec[len(name):]}" if len(name) < len(spec) else name
