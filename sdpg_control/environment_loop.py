"""The dm_env run loop: episodes of an environment with an actor, counted, timed and logged."""
import time
from typing import Optional

import dm_env

from sdpg_control import core, counting, loggers
from sdpg_control.envs import events


class EnvironmentLoop:
  """Runs episodes of ``environment`` with ``actor`` (after Acme's EnvironmentLoop).

  A training loop (``should_update=True``) lets the actor observe and update after every step. An evaluation loop
  (``should_update=False``) gives the actor each timestep to observe as well, but an evaluation actor is built without
  an adder (see the agents' builders), so it writes nothing to replay, and ``update`` is never called.

  Each episode's result (written to ``logger`` and returned) holds ``episode_return`` (the undiscounted sum of
  rewards), ``episode_length``, ``steps_per_second`` and the cumulative counts ``{label}_steps`` and
  ``{label}_episodes``, plus the seconds spent in the environment, the actor and the updates, and, for environments
  that report risky events (``sdpg_control.envs.events``), ``risk_events``: how many the episode had.

  Steps are counted in *frames* (raw simulator control steps, as the field reports them): each agent step of an
  environment with action repeat k counts ``frames_per_step = k`` frames, so ``episode_length`` and
  ``{label}_steps`` are 1000 per Control Suite episode whatever the repeat.
  """

  def __init__(self, environment: dm_env.Environment, actor: core.Actor, counter: Optional[counting.Counter] = None,
               logger: Optional[loggers.Logger] = None, label: str = "train", should_update: bool = True,
               frames_per_step: int = 1):
    if frames_per_step < 1:
      raise ValueError(f"frames_per_step must be >= 1, got {frames_per_step}")
    self._frames_per_step = int(frames_per_step)
    self._environment = environment
    self._actor = actor
    self._counter = counter if counter is not None else counting.Counter()
    self._logger = logger if logger is not None else loggers.NoOpLogger()
    self._label = label
    self._should_update = should_update

  def run_episode(self, max_steps: Optional[int] = None) -> dict:
    """Runs one episode (or until ``max_steps`` frames, leaving it unfinished); returns and logs its result."""
    start = time.perf_counter()
    env_time = actor_time = update_time = 0.0
    t0 = time.perf_counter()
    timestep = self._environment.reset()
    env_time += time.perf_counter() - t0
    self._actor.observe_first(timestep)
    episode_return, episode_length = 0.0, 0
    while not timestep.last() and (max_steps is None or episode_length < max_steps):
      t0 = time.perf_counter()
      action = self._actor.select_action(timestep.observation)
      t1 = time.perf_counter()
      timestep = self._environment.step(action)
      t2 = time.perf_counter()
      self._actor.observe(action, timestep)
      t3 = time.perf_counter()
      if self._should_update:
        self._actor.update()
      t4 = time.perf_counter()
      env_time += t2 - t1
      actor_time += (t1 - t0) + (t3 - t2)
      update_time += t4 - t3
      episode_return += float(timestep.reward)
      episode_length += self._frames_per_step
      self._counter.increment(**{f"{self._label}_steps": self._frames_per_step})
    if timestep.last():
      self._counter.increment(**{f"{self._label}_episodes": 1})
    elapsed = time.perf_counter() - start
    result = {
        f"{self._label}_steps": self._counter.get(f"{self._label}_steps"),
        f"{self._label}_episodes": self._counter.get(f"{self._label}_episodes"),
        "episode_return": episode_return,
        "episode_length": episode_length,
        "steps_per_second": episode_length / max(elapsed, 1e-9),
        "env_seconds": env_time,
        "actor_seconds": actor_time,
        "update_seconds": update_time,
        "episode_seconds": elapsed,
    }
    risk_events = events.episode_risk_events(self._environment)
    if risk_events is not None:
      result["risk_events"] = risk_events
    self._logger.write(result)
    return result

  def run(self, num_episodes: Optional[int] = None, num_steps: Optional[int] = None) -> list[dict]:
    """Runs whole episodes until ``num_episodes`` episodes or at least ``num_steps`` frames are done."""
    if (num_episodes is None) == (num_steps is None):
      raise ValueError("give exactly one of num_episodes and num_steps")
    results, steps = [], 0
    while (num_episodes is not None and len(results) < num_episodes) or (num_steps is not None and steps < num_steps):
      results.append(self.run_episode())
      steps += results[-1]["episode_length"]
    return results

