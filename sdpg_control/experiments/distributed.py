"""Distributed actors on Ray: N actor processes feed one learner, which owns replay and the rate limiter.

Each :class:`ActorWorker` is a Ray actor with its own environment (seed ``seed + 1000 * (i + 1)``, and a new seed each
time it is restarted), its own exploration key and its own n-step adder. It acts with the behaviour policy and the
latest policy parameters it was sent, and returns its n-step transitions in *chunks* of ``chunk_size`` agent steps
(``chunk_size * action_repeat`` frames; every other count here is in frames).

The learner process (:class:`DistributedExperiment`) keeps one ``collect`` call in flight per actor. When a chunk
arrives it inserts the transitions into replay, runs the updates that the rate limiter now owes (the same count-based
schedule as the single-process driver, so the updates-per-insert ratio holds whatever the speeds: a fast actor waits
for its next ``collect`` until the learner has caught up), sends fresh parameters with that actor's next ``collect``
once ``refresh_every`` env steps have passed since that actor's last refresh, evaluates and checkpoints on schedule.
At most ``num_actors`` chunks are in flight, so the ratio is exact after every chunk and lags by at most
``num_actors * chunk_size`` inserts in between. Evaluation runs in the learner process.

An actor that dies (its process is killed, or ``collect`` raises) is logged to ``actors.csv`` and replaced by a new
one with a new seed; training goes on. A checkpoint holds the learner, replay, counters and the evaluation state, not
the actors' episodes in progress: a resumed distributed run starts fresh actor episodes (unlike the single-process
driver, it is not bit-identical to an uninterrupted run, since the actors' speeds already make it non-deterministic).
"""
import os
from typing import Callable, Optional

import numpy as np

from sdpg_control import actors, conditioning, core, envs, specs, types
from sdpg_control.experiments import local_ray
from sdpg_control.experiments.builder import AgentBuilder
from sdpg_control.experiments.config import ExperimentConfig
from sdpg_control.experiments.run_experiment import DivergenceError, Experiment
from sdpg_control.experiments.sweep import SINGLE_THREAD_ENV
from sdpg_control.loggers import CSVLogger
from sdpg_control.replay import NStepAdder


class _Params(core.VariableSource):
  def __init__(self):
    self.params = None

  def get_variables(self, names):
    return [self.params for _ in names]


class ActorWorker:
  """The body of one Ray actor: an environment, the behaviour policy and an n-step adder (wrapped by ray.remote)."""

  def __init__(self, builder_factory: Callable[[], AgentBuilder], config: ExperimentConfig, seed: int):
    for key, value in SINGLE_THREAD_ENV.items():  # one CPU per actor: XLA reads these when its backend starts
      os.environ.setdefault(key, value)
    builder = builder_factory()
    agent_config = builder.config
    self._env = envs.make_environment(config.task, seed, config.action_repeat, config.time_limit)
    self._frames_per_step = config.action_repeat
    spec = specs.make_environment_spec(self._env)
    self._chunk: list = []
    self._adder = NStepAdder(self._chunk.append, agent_config.n_step, agent_config.discount)
    self._source = _Params()
    self._actor = actors.FeedForwardActor(builder.make_policy(spec, evaluation=False), self._source, seed + 1,
                                          self._adder)
    self._timestep = None
    self._episode_return = 0.0
    self._episode_length = 0
    self.seed = seed

  def collect(self, num_steps: int, params=None) -> dict:
    """Acts ``num_steps`` agent steps (across episode ends); returns the chunk of transitions, its frames
    (``env_steps``) and the finished episodes (lengths in frames)."""
    if params is not None:
      self._source.params = params
    if self._source.params is None:
      raise RuntimeError("collect called before the actor was sent parameters")
    episodes = []
    for _ in range(num_steps):
      if self._timestep is None or self._timestep.last():
        self._timestep = self._env.reset()
        self._actor.observe_first(self._timestep)
        self._episode_return, self._episode_length = 0.0, 0
      action = self._actor.select_action(self._timestep.observation)
      self._timestep = self._env.step(action)
      self._actor.observe(action, self._timestep)
      self._episode_return += float(self._timestep.reward)
      self._episode_length += self._frames_per_step
      if self._timestep.last():
        episode = {"episode_return": self._episode_return, "episode_length": self._episode_length}
        risk_events = envs.episode_risk_events(self._env)
        if risk_events is not None:
          episode["risk_events"] = risk_events
        episodes.append(episode)
    transitions = self._chunk[:]
    self._chunk.clear()
    stacked = types.Transition(*(np.stack(field) for field in zip(*transitions))) if transitions else None
    return {"transitions": stacked, "env_steps": num_steps * self._frames_per_step, "episodes": episodes,
            "seed": self.seed}


class DistributedExperiment(Experiment):
  """The :class:`Experiment` driver with its acting done by ``num_actors`` Ray actors (module docstring)."""

  def __init__(self, config: ExperimentConfig, builder_factory: Callable[[], AgentBuilder], workdir: str,
               num_actors: int, chunk_size: int = 50, refresh_every: int = 1000, progress: bool = True,
               actor_num_cpus: float = 1.0, on_chunk: Optional[Callable[["DistributedExperiment"], None]] = None):
    if num_actors < 1:
      raise ValueError(f"num_actors must be >= 1, got {num_actors}")
    if chunk_size < 1:
      raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    if refresh_every < 1:
      raise ValueError(f"refresh_every must be >= 1, got {refresh_every}")
    super().__init__(config, builder_factory(), workdir, progress)
    if conditioning.is_conditioned(self.measure):
      raise ValueError(f"a risk range ({self.measure}) trains a conditioned actor, which --num_actors does not support "
                       "yet; train it in one process")
    self.builder_factory = builder_factory
    self.num_actors, self.chunk_size, self.refresh_every = num_actors, chunk_size, refresh_every
    self.actor_num_cpus = actor_num_cpus
    self.on_chunk = on_chunk
    self.workers: list = []
    self.restarts = [0] * num_actors
    self.inserts_per_actor = [0] * num_actors
    self.first_observations: list = [None] * num_actors
    self._actor_log = CSVLogger(workdir, "actors")

  def _seed(self, index: int) -> int:
    return self.config.seed + 1000 * (index + 1) + 100_000 * self.restarts[index]

  def _start_worker(self, index: int):
    import ray
    remote_cls = ray.remote(num_cpus=self.actor_num_cpus, max_restarts=0)(ActorWorker)
    return remote_cls.remote(self.builder_factory, self.config, self._seed(index))

  def _params(self):
    import ray
    return ray.put(self.learner.get_variables(["policy"])[0])

  def run(self) -> dict:
    import ray
    if not ray.is_initialized():
      local_ray.init(num_cpus=max(os.cpu_count() or 1, self.num_actors + 1))
    config = self.config
    total = config.num_steps
    self.workers = [self._start_worker(i) for i in range(self.num_actors)]
    params_ref = self._params()
    last_refresh = [self.counter.get("train_steps")] * self.num_actors
    pending = {w.collect.remote(self.chunk_size, params_ref): i for i, w in enumerate(self.workers)}
    self._evaluate_if_due()
    while self.counter.get("train_steps") < total:
      ready, _ = ray.wait(list(pending), num_returns=1)
      index = pending.pop(ready[0])
      try:
        chunk = ray.get(ready[0])
      except (ray.exceptions.RayActorError, ray.exceptions.RayTaskError) as e:
        self._replace(index, e)
        params_ref = self._params()
        last_refresh[index] = self.counter.get("train_steps")
        pending[self.workers[index].collect.remote(self.chunk_size, params_ref)] = index
        continue
      self._insert(index, chunk)
      try:
        self.learning_actor.update()  # the updates the rate limiter owes after these inserts
      except DivergenceError as e:
        for worker in self.workers:
          ray.kill(worker)
        self._stop_diverged(e)
      steps = self.counter.get("train_steps")
      if self.progress:
        self.progress.update(steps)
      if self.on_chunk is not None:
        self.on_chunk(self)
      if steps >= total:
        break
      self._evaluate_if_due()
      if steps - self._last_checkpoint >= config.checkpoint_every:
        self.save_checkpoint()
      fresh = None
      if steps - last_refresh[index] >= self.refresh_every:
        params_ref = self._params()
        fresh, last_refresh[index] = params_ref, steps
      frames_per_chunk = self.chunk_size * config.action_repeat
      remaining = total - steps - len(pending) * frames_per_chunk  # frames not yet asked for
      if remaining > 0:
        agent_steps = min(self.chunk_size, -(-remaining // config.action_repeat))
        pending[self.workers[index].collect.remote(agent_steps, fresh)] = index
      elif not pending:
        break
    for worker in self.workers:
      ray.kill(worker)
    self.workers = []
    return self._finish()

  def _insert(self, index: int, chunk: dict) -> None:
    batch = chunk["transitions"]
    if batch is not None:
      if self.first_observations[index] is None:
        self.first_observations[index] = np.array(batch.observation[0])
      for i in range(len(batch.reward)):
        self.insert(types.Transition(*(field[i] for field in batch)))
      self.inserts_per_actor[index] += len(batch.reward)
    self.counter.increment(train_steps=chunk["env_steps"])
    for episode in chunk["episodes"]:
      episodes = self.counter.increment(train_episodes=1)["train_episodes"]
      self._logs["train"].write({"env_steps": self.counter.get("train_steps"), "episodes": episodes,
                                 "learner_steps": self.counter.get("learner_steps"), "actor": index,
                                 "actor_seed": chunk["seed"], **episode})
      if self.progress:
        self.progress.train_return = episode["episode_return"]

  def _replace(self, index: int, error: Exception) -> None:
    import ray
    message = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
    print(f"actor {index} failed ({message[:200]}); restarting it", flush=True)
    try:
      ray.kill(self.workers[index])
    except Exception:  # already dead
      pass
    self.restarts[index] += 1
    self._actor_log.write({"env_steps": self.counter.get("train_steps"), "actor": index,
                           "restarts": self.restarts[index], "new_seed": self._seed(index), "error": message[:500]})
    self.workers[index] = self._start_worker(index)
