"""The thin Learner shell that every agent of this toolkit shares around its pure, jitted ``update``."""
from typing import Any, Callable, Mapping, NamedTuple, Optional, Sequence

import jax
import numpy as np
import optax

from sdpg_control import core, types

UpdateFn = Callable[[Any, types.Transition], tuple[Any, Mapping[str, Any]]]


def every(period: int, count, step: Callable, skip: Callable, *args):
  """``step(*args)`` when ``count % period == 0``, else ``skip(*args)`` (inside jit: ``lax.cond``, so only one branch
  runs); ``period`` 1 calls ``step`` directly, so the computation is exactly the undelayed one.

  Both return ``(outputs, metrics)``; ``skip`` returns the outputs alone and its metrics are ``step``'s as zeros
  (finite, so the divergence check passes; learner.csv logs the last update of a row, an actor step whenever the
  row's interval is a multiple of ``period``). Used for TD3's delayed actor and target updates."""
  if period == 1:
    return step(*args)
  _, metric_shapes = jax.eval_shape(step, *args)
  zeros = jax.tree_util.tree_map(lambda s: jax.numpy.zeros(s.shape, s.dtype), metric_shapes)
  return jax.lax.cond(count % period == 0, step, lambda *a: (skip(*a), zeros), *args)


def hold_actor(state, critic_params):
  """The ``skip`` of a delayed actor step (:func:`every`): the actor, its optimiser and the targets as they were.
  ``state`` has ``policy_params``, ``policy_opt_state``, ``target_policy_params``, ``target_critic_params``."""
  del critic_params
  return state.policy_params, state.policy_opt_state, state.target_policy_params, state.target_critic_params


def apply_actor_step(policy_opt, state, critic_params, policy_grads, tau, actor_loss, actor_aux):
  """The ``step`` of :func:`every` after the actor's gradient: one optimiser step of the actor from ``state``'s
  parameters, then the Polyak update of both targets by ``tau`` towards the new actor and ``critic_params`` (``tau``
  None: the targets as they were, for a caller's periodic copy). Returns :func:`hold_actor`'s four trees and the
  step's metrics (``actor_loss``, the auxiliaries ``actor_aux``, ``policy_grad_norm``)."""
  policy_updates, policy_opt_state = policy_opt.update(policy_grads, state.policy_opt_state)
  policy_params = optax.apply_updates(state.policy_params, policy_updates)
  targets = (state.target_policy_params, state.target_critic_params)
  if tau is not None:
    targets = optax.incremental_update((policy_params, critic_params), targets, tau)
  return ((policy_params, policy_opt_state, *targets),
          {"actor_loss": actor_loss, **actor_aux, "policy_grad_norm": optax.tree.norm(policy_grads)})


def update_metrics(critic_loss, critic_aux, critic_grads, actor_metrics) -> dict:
  """One update's metrics: the critic's loss, auxiliaries and gradient norm, and the actor step's metrics
  (``actor_loss``, ``policy_grad_norm`` and its auxiliaries; zeros on a held step)."""
  actor_aux = {k: v for k, v in actor_metrics.items() if k not in ("actor_loss", "policy_grad_norm")}
  return {"critic_loss": critic_loss, "actor_loss": actor_metrics["actor_loss"], **critic_aux, **actor_aux,
          "critic_grad_norm": optax.tree.norm(critic_grads), "policy_grad_norm": actor_metrics["policy_grad_norm"]}


class JaxLearner(core.Learner):
  """Samples a batch, runs ``update(state, batch) -> (state, metrics)`` (jitted once) and returns the metrics.

  ``variables`` maps names (``"policy"``, ``"critic"``) to functions of the state, for :meth:`get_variables`.
  ``state`` is a NamedTuple of arrays (params, target params, optimiser states, PRNG key, step counter).
  """

  def __init__(self, update: UpdateFn, initial_state: NamedTuple, sample: Callable[[], types.Transition],
               variables: Mapping[str, Callable[[Any], Any]], diagnostics: Optional[Callable] = None,
               updates_per_call: int = 1):
    self._update_fn = update
    self.donate_state = False
    self.updates_per_call = updates_per_call
    self._diagnostics = None if diagnostics is None else jax.jit(diagnostics)
    self._last_batch = None
    self._state = initial_state
    self._sample = sample
    self._variables = dict(variables)

  @property
  def state(self):
    return self._state

  def step(self) -> Mapping[str, float]:
    self._last_batch = self._sample()
    self._state, metrics = self._update(self._state, self._last_batch)
    self._after_updates(1, metrics, stacked=False)
    return metrics

  def _after_updates(self, num_updates: int, metrics: Mapping[str, Any], stacked: bool) -> None:
    """A hook after each jitted call of ``num_updates`` updates (``metrics``: device arrays, stacked [K] when
    ``stacked``); nothing by default. Reading a metric here waits for the update: do it rarely."""

  @property
  def donate_state(self) -> bool:
    """Whether the jitted updates donate the old state's buffers to the new state (``jax.jit``'s
    ``donate_argnums``), so XLA can write the new parameters and optimiser moments in place instead of into fresh
    buffers. The computation is the same; what changes is that arrays taken from :attr:`state` or
    :meth:`get_variables` before an update are deleted by it (copy them, as :meth:`save` does, to keep them)."""
    return self._donate_state

  @donate_state.setter
  def donate_state(self, donate: bool) -> None:
    if not isinstance(donate, (bool, np.bool_)):
      raise ValueError(f"donate_state = {donate!r} is not allowed; allowed: True or False")
    self._donate_state = bool(donate)
    donate_argnums = (0,) if self._donate_state else ()
    update = self._update_fn
    self._update = jax.jit(update, donate_argnums=donate_argnums)
    # K updates in one jitted call: ``lax.scan`` of the same update over K batches stacked on the host, drawn in the
    # order K step() calls would draw them, so the result is the same computation (tests/test_fused_updates.py).
    self._fused_update = jax.jit(lambda state, batches: jax.lax.scan(update, state, batches),
                                 donate_argnums=donate_argnums)

  @property
  def updates_per_call(self) -> int:
    """K: :meth:`step_many` runs its updates K per jitted call (1: one call per update)."""
    return self._updates_per_call

  @updates_per_call.setter
  def updates_per_call(self, k: int) -> None:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
      raise ValueError(f"updates_per_call = {k!r} is not allowed; allowed: an integer >= 1")
    self._updates_per_call = int(k)

  def step_many(self, num_updates: int) -> Mapping[str, np.ndarray]:
    """``num_updates`` updates: ``num_updates // K`` fused calls of K, the rest one call each (two compiled
    functions whatever the count). Returns each update's metrics on the host, stacked [num_updates]; reading them
    back waits for the updates."""
    k, groups, done = self._updates_per_call, [], 0
    while k > 1 and num_updates - done >= k:
      batches = [self._sample() for _ in range(k)]
      self._last_batch = batches[-1]
      stacked = jax.tree_util.tree_map(lambda *xs: np.stack(xs), *batches)
      self._state, metrics = self._fused_update(self._state, stacked)
      self._after_updates(k, metrics, stacked=True)
      groups.append((metrics, True))
      done += k
    for _ in range(num_updates - done):
      groups.append((self.step(), False))
    groups = jax.device_get(groups)
    if not groups:
      return {}
    return {key: np.concatenate([m[key] if stacked else np.asarray(m[key])[None] for m, stacked in groups])
            for key in groups[0][0]}

  def diagnose(self) -> Mapping[str, Any]:
    """Metrics too costly for every update (``diagnostics(state, batch)``, jitted) on the last update's batch, so
    that they draw no random numbers; {} if the agent has none or no update ran yet.

    The driver calls this only when it logs a learner.csv row, so the hot path pays nothing for them."""
    if self._diagnostics is None or self._last_batch is None:
      return {}
    return self._diagnostics(self._state, self._last_batch)

  def get_variables(self, names: Sequence[str]) -> list[Any]:
    return [self._variables[name](self._state) for name in names]

  def save(self) -> Any:
    return jax.tree_util.tree_map(np.array, self._state)   # copies: valid after later (donating) updates

  def restore(self, state: Any) -> None:
    expected = jax.tree_util.tree_structure(self._state)
    got = jax.tree_util.tree_structure(state)
    if expected != got:
      raise ValueError(f"learner checkpoint does not match this agent's state: expected {expected}, got {got}")
    for a, b in zip(jax.tree_util.tree_leaves(self._state), jax.tree_util.tree_leaves(state)):
      if np.shape(a) != np.shape(b):
        raise ValueError(f"learner checkpoint has an array of shape {np.shape(b)} where {np.shape(a)} is expected "
                         "(different network sizes?)")
    self._state = jax.tree_util.tree_map(jax.numpy.array, state)   # its own copy (a donating update deletes it)
