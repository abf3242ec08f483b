"""Evaluation of a trained policy: episode returns, and the critic's predicted return distribution at the initial
states against the Monte-Carlo discounted returns actually obtained from them.

The Control Suite ends every episode at its time limit with discount 1 (a truncation, not a termination), so the
critic at a start state predicts the discounted return past the limit as well. The Monte-Carlo sum of an episode
stops there; the comparison is only fair with that rest added back: ``bootstrapped_returns`` adds
``gamma^T V(s_T)``, the critic's mean at the state where the episode was cut, weighted by the discount the episode
had left (0 after a true termination)."""
from typing import Callable, Optional

import jax
import numpy as np

from sdpg_control import core
from sdpg_control.envs import events
from sdpg_control.experiments.builder import ReturnDistribution


# An action component beyond this magnitude is saturated: for a tanh policy tanh'(x) = 1 - a^2 < 0.01 there
# (|x| > 3), so the actor's gradient reaches its pre-tanh layer at under 1% of its strength at a = 0.
SATURATION_LEVEL = 0.995


def wasserstein1(x, x_weights, y, y_weights) -> float:
  """1-Wasserstein distance ``int |F_x - F_y| dz`` between two weighted discrete distributions on the real line."""
  x, y = np.asarray(x, np.float64).ravel(), np.asarray(y, np.float64).ravel()
  wx = np.asarray(x_weights, np.float64).ravel()
  wy = np.asarray(y_weights, np.float64).ravel()
  wx, wy = wx / wx.sum(), wy / wy.sum()
  values = np.concatenate([x, y])
  order = np.argsort(values, kind="stable")
  values = values[order]
  mass = np.concatenate([wx, -wy])[order]          # +x mass, -y mass
  cdf_gap = np.cumsum(mass)[:-1]                    # F_x - F_y between consecutive support points
  return float(np.sum(np.abs(cdf_gap) * np.diff(values)))


def run_episodes(environment, policy: Callable, params, num_episodes: int, discount: float, seed: int,
                 on_step: Optional[Callable] = None) -> dict:
  """Runs deterministic episodes; returns initial observations [E, O], first actions [E, A], undiscounted returns
  [E], discounted returns ``sum_t discount**t r_{t+1}`` [E], episode lengths [E], the share of all action
  components with ``|a| > SATURATION_LEVEL`` (``saturated_fraction``, a float) and, for environments that report
  risky events (``sdpg_control.envs.events``), ``risk_events`` [E]. For the part of the return past each
  episode's end: the last observations [E, O], the policy's actions there [E, A] and ``tail_factors`` [E]
  (``prod_t discount * d_t`` over the episode: ``discount**T`` after a truncation, 0 after a termination).
  ``on_step(timestep)`` sees every step."""
  policy = jax.jit(policy)
  key = jax.random.PRNGKey(seed)
  first_obs, first_actions, returns, discounted, lengths, risk_events = [], [], [], [], [], []
  last_obs, last_actions, tail_factors = [], [], []
  saturated, components = 0, 0
  for _ in range(num_episodes):
    timestep = environment.reset()
    first_obs.append(np.asarray(timestep.observation))
    total, disc, factor, t = 0.0, 0.0, 1.0, 0
    while not timestep.last():
      key, sub = jax.random.split(key)
      action = np.asarray(policy(params, sub, timestep.observation))
      if t == 0:
        first_actions.append(action)
      saturated += int(np.sum(np.abs(action) > SATURATION_LEVEL))
      components += action.size
      timestep = environment.step(action)
      if on_step is not None:
        on_step(timestep)
      total += float(timestep.reward)
      disc += factor * float(timestep.reward)
      factor *= discount * float(timestep.discount)
      t += 1
    key, sub = jax.random.split(key)
    last_obs.append(np.asarray(timestep.observation))
    last_actions.append(np.asarray(policy(params, sub, timestep.observation)))
    tail_factors.append(factor)
    returns.append(total)
    discounted.append(disc)
    lengths.append(t)
    risk_events.append(events.episode_risk_events(environment))
  result = {"initial_observations": np.stack(first_obs), "initial_actions": np.stack(first_actions),
            "returns": np.array(returns), "discounted_returns": np.array(discounted), "lengths": np.array(lengths),
            "last_observations": np.stack(last_obs), "last_actions": np.stack(last_actions),
            "tail_factors": np.array(tail_factors),
            "saturated_fraction": saturated / components if components else float("nan")}
  if risk_events[0] is not None:
    result["risk_events"] = np.array(risk_events)
  return result


def risk_event_report(risk_events: np.ndarray, lengths: np.ndarray) -> dict:
  """Risky events per episode [E] summarised: mean and std per episode, share of episodes with any, rate per step."""
  risk_events = np.asarray(risk_events, np.float64)
  return {"per_episode_mean": float(risk_events.mean()), "per_episode_std": float(risk_events.std()),
          "episodes_with_any": float(np.mean(risk_events > 0)),
          "per_step": float(risk_events.sum() / max(1, int(np.sum(lengths)))), "episodes": int(risk_events.size)}


def pooled_prediction(dist: ReturnDistribution) -> tuple[np.ndarray, np.ndarray]:
  """The equal-weight mixture over states of the predicted distributions, as (values, weights)."""
  if dist.samples is not None:
    samples = np.asarray(dist.samples)
    return samples.ravel(), np.full(samples.size, 1.0 / samples.size)
  probs, atoms = np.asarray(dist.probs), np.asarray(dist.atoms)
  return atoms, probs.mean(axis=0)


def state_means(dist: ReturnDistribution) -> np.ndarray:
  """The mean of each state's predicted distribution: [E]."""
  if dist.samples is not None:
    return np.asarray(dist.samples, np.float64).mean(axis=-1)
  return np.asarray(dist.probs, np.float64) @ np.asarray(dist.atoms, np.float64)


def bootstrapped_returns(discounted_returns, tail_factors, tail_values) -> np.ndarray:
  """``G_0 + f_T V(s_T)`` [E]: each episode's Monte-Carlo discounted return [E] with the rest past its end taken
  from the critic, ``tail_values`` [E] being the critic's mean at the last state (and the policy's action there)
  and ``tail_factors`` [E] the discount left at the end (``gamma^T`` after a truncation, 0 after a termination).
  Only the rest's mean is added: its spread past the time limit is left out (weight ``gamma^T``)."""
  return (np.asarray(discounted_returns, np.float64)
          + np.asarray(tail_factors, np.float64) * np.asarray(tail_values, np.float64))


def critic_view(dist: ReturnDistribution, measure) -> np.ndarray:
  """The risk measure of each state's predicted distribution: [E]."""
  if dist.samples is not None:
    return np.asarray(measure.from_samples(dist.samples))
  return np.asarray(measure.from_categorical(dist.probs, dist.atoms))


def pooled_view(dist: ReturnDistribution, measure) -> float:
  """The risk measure of the pooled prediction (the equal-weight mixture over states of the predicted distributions).

  This, not the mean over states of each state's measure (:func:`critic_view`), is what the measure of Monte-Carlo
  returns from those states estimates: the returns pool the spread between start states with the spread within each.
  For a tail measure the mean of per-state values is the larger (two states certain of 0 and of 10: each state's
  CVaR-0.1 is its value, mean 5; the pool's CVaR-0.1 is 0), so on a task whose returns vary mostly with the start
  state the mean of per-state values sits above the Monte-Carlo tail even for an exact critic."""
  if dist.samples is not None:
    return float(measure.from_samples(np.asarray(dist.samples).ravel()))   # every state has the same N samples
  return float(measure.from_categorical(np.asarray(dist.probs).mean(axis=0), dist.atoms))


def critic_report(dist: ReturnDistribution, discounted_returns: np.ndarray, measures,
                  bootstrapped: Optional[np.ndarray] = None) -> dict:
  """How the critic's predictions at the start states compare with the Monte-Carlo discounted returns [E] of the
  episodes that followed: W1 of the pooled distributions, the predicted and the actual mean, and for each measure
  its mean over states of the predicted distributions (``predicted_<m>``), its value on the pooled prediction
  (``predicted_pooled_<m>``: the one to set against Monte-Carlo, :func:`pooled_view`) and its value on the
  Monte-Carlo returns. With
  ``bootstrapped`` [E] (``bootstrapped_returns``: the same returns with the rest past the time limit added), the
  Monte-Carlo columns again under ``monte_carlo_bootstrapped_*`` and ``w1_predicted_vs_bootstrapped``: the fair
  comparison for a task that ends by truncation."""
  values, weights = pooled_prediction(dist)
  mc = np.asarray(discounted_returns, np.float64)
  report = {"w1_predicted_vs_monte_carlo": wasserstein1(values, weights, mc, np.ones_like(mc)),
            "predicted_mean": float(np.sum(values * weights) / np.sum(weights)),
            "monte_carlo_discounted_mean": float(mc.mean())}
  if bootstrapped is not None:
    boot = np.asarray(bootstrapped, np.float64)
    report.update({"w1_predicted_vs_bootstrapped": wasserstein1(values, weights, boot, np.ones_like(boot)),
                   "monte_carlo_bootstrapped_mean": float(boot.mean())})
  for measure in measures:
    report[f"predicted_{measure}"] = float(np.mean(critic_view(dist, measure)))
    report[f"predicted_pooled_{measure}"] = pooled_view(dist, measure)
    report[f"monte_carlo_{measure}"] = float(measure.from_samples(mc))
    if bootstrapped is not None:
      report[f"monte_carlo_bootstrapped_{measure}"] = float(measure.from_samples(boot))
  return report


class EpisodeRecorder(core.Actor):
  """Wraps an evaluation actor and records, per episode, its first observation [O], first action [A] and discounted
  return ``sum_t discount**t r_{t+1}`` (the quantity the critic predicts at the start state), and for the rest past
  its end (``bootstrapped_returns``) its last observation [O], the actor's action there [A] and the discount left
  (``tail_factors``)."""

  def __init__(self, actor: core.Actor, discount: float):
    self._actor, self._discount = actor, float(discount)
    self.clear()

  def clear(self) -> None:
    self.first_observations, self.first_actions, self.discounted_returns = [], [], []
    self.last_observations, self.last_actions, self.tail_factors = [], [], []
    self._factor = 1.0

  def select_action(self, observation):
    action = self._actor.select_action(observation)
    if len(self.first_actions) < len(self.first_observations):
      self.first_actions.append(np.asarray(action))
    return action

  def observe_first(self, timestep) -> None:
    self.first_observations.append(np.asarray(timestep.observation))
    self.discounted_returns.append(0.0)
    self._factor = 1.0
    self._actor.observe_first(timestep)

  def observe(self, action, next_timestep) -> None:
    self.discounted_returns[-1] += self._factor * float(next_timestep.reward)
    self._factor *= self._discount * float(next_timestep.discount)
    self._actor.observe(action, next_timestep)
    if next_timestep.last():
      self.last_observations.append(np.asarray(next_timestep.observation))
      self.last_actions.append(np.asarray(self._actor.select_action(next_timestep.observation)))
      self.tail_factors.append(self._factor)

  def update(self) -> None:
    self._actor.update()
