"""Perturbations that apply to any task: random pushes on the robot and Gaussian action noise.

They are selected with modifiers after the task name, anywhere a task name is accepted::

    walker_walk+push                      pushes with the defaults below
    cheetah_run+push:force=100:rate=1     100 N pushes, one per second on average
    walker_walk+action_noise:sigma=0.2    N(0, 0.2^2) noise on every canonical action
    walker_walk+push+action_noise         both (applied in the order written, innermost first)

``push`` (an event source: each push counts as one risky event):
  at every control step that is not already part of a push, a push starts with probability ``rate * dt`` (``dt``: the
  control timestep, so ``rate`` is pushes per second). A push applies a force of ``force`` newtons, in a direction
  drawn uniformly on the sphere, to the robot's root body (the first body under the world: the torso of walker,
  cheetah, hopper, humanoid, the cart of cartpole, the point mass) through ``physics.data.xfrc_applied``, for
  ``duration`` seconds. Defaults: ``force`` = the weight of the root body's subtree (the whole robot, m * 9.81),
  ``rate`` = 0.5 per second, ``duration`` = 0.1 s.

``action_noise`` (not an event source; it has no discrete events):
  every action a in [-1, 1] becomes clip(a + sigma * eps, -1, 1) with eps ~ N(0, I) before it reaches the physics
  (applied in canonical units, so sigma means the same on every task). Default ``sigma`` = 0.1.

Each wrapper draws from its own ``numpy.random.RandomState`` (``.random``), seeded from the environment seed and the
wrapper's position in the stack; ``sdpg_control.envs.state`` saves and restores it with the task's.
"""
import math
from typing import Optional

import numpy as np

from sdpg_control.envs import events, wrappers

GRAVITY = 9.81


class PushPerturbation(events.EventCounter, wrappers.Wrapper):
  """Random pushes on the root body of a raw dm_control environment (module docstring)."""

  def __init__(self, environment, seed: int, force: Optional[float] = None, rate: float = 0.5,
               duration: float = 0.1, body: int = 1):
    super().__init__(environment)
    physics = environment.physics
    if not 0 < body < physics.model.nbody:
      raise ValueError(f"push: body index {body} is not a body of this model (1..{physics.model.nbody - 1})")
    self._body = body
    self.force = float(physics.model.body_subtreemass[body] * GRAVITY if force is None else force)
    dt = environment.control_timestep()
    self.start_prob = float(rate) * dt
    if not 0.0 <= self.start_prob <= 1.0:
      raise ValueError(f"push: rate={rate} per second gives a start probability {self.start_prob} per control step "
                       f"(dt={dt} s); it must lie in [0, 1]")
    self.push_steps = max(1, int(math.ceil(duration / dt - 1e-9)))
    self.random = np.random.RandomState(seed)
    self._remaining = 0

  def _clear(self):
    self._environment.physics.data.xfrc_applied[self._body, :3] = 0.0
    self._remaining = 0

  def reset(self):
    self._clear()
    self._reset_events()
    return self._environment.reset()

  def step(self, action):
    started = False
    if self._remaining == 0 and self.random.uniform() < self.start_prob:
      direction = self.random.normal(size=3)
      direction /= max(np.linalg.norm(direction), 1e-12)
      self._environment.physics.data.xfrc_applied[self._body, :3] = self.force * direction
      self._remaining = self.push_steps
      started = True
    timestep = self._environment.step(action)
    self._record_event(started)
    if self._remaining > 0:
      self._remaining -= 1
      if self._remaining == 0:
        self._clear()
    if timestep.last():
      self._clear()
    return timestep


class ActionNoise(wrappers.Wrapper):
  """Gaussian noise on canonical actions, clipped to the action bounds (module docstring)."""

  def __init__(self, environment, seed: int, sigma: float = 0.1):
    super().__init__(environment)
    if not (math.isfinite(sigma) and sigma >= 0.0):
      raise ValueError(f"action_noise: sigma must be a finite number >= 0, got {sigma}")
    self.sigma = float(sigma)
    spec = environment.action_spec()
    self._low = np.broadcast_to(np.asarray(spec.minimum, np.float64), spec.shape)
    self._high = np.broadcast_to(np.asarray(spec.maximum, np.float64), spec.shape)
    self._dtype = spec.dtype
    self.random = np.random.RandomState(seed)

  def step(self, action):
    action = np.asarray(action, np.float64)
    half_range = 0.5 * (self._high - self._low)
    noisy = action + self.sigma * half_range * self.random.normal(size=action.shape)
    return self._environment.step(np.clip(noisy, self._low, self._high).astype(self._dtype))


# name -> (wrapper class, {parameter: type}) for the modifier syntax.
MODIFIERS = {
    "push": (PushPerturbation, {"force": float, "rate": float, "duration": float}),
    "action_noise": (ActionNoise, {"sigma": float}),
}
