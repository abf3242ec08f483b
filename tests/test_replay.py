import dm_env
import numpy as np
import pytest

from sdpg_control import types
from sdpg_control.replay import NStepAdder, RateLimiter, ReplayBuffer

GAMMA = 0.9


def _episode(rewards, terminal):
  """Timesteps of an episode with observations 0, 1, ..., len(rewards) and the given rewards."""
  steps = [dm_env.restart(np.array([0.0], np.float32))]
  for k, r in enumerate(rewards, start=1):
    obs = np.array([float(k)], np.float32)
    if k < len(rewards):
      steps.append(dm_env.transition(r, obs, 1.0))
    elif terminal:
      steps.append(dm_env.termination(r, obs))
    else:
      steps.append(dm_env.truncation(r, obs, 1.0))
  return steps


def _run_adder(rewards, terminal, n):
  written = []
  adder = NStepAdder(written.append, n_step=n, discount=GAMMA)
  steps = _episode(rewards, terminal)
  adder.add_first(steps[0])
  for k, ts in enumerate(steps[1:]):
    adder.add(np.array([float(k)], np.float32), ts)
  return written


def _check(written, expected):
  """expected: rows of (o_tm1, reward, discount, o_t)."""
  assert len(written) == len(expected)
  for tr, (o, r, d, o_next) in zip(written, expected):
    assert tr.observation[0] == o and tr.action[0] == o and tr.next_observation[0] == o_next
    assert tr.reward == pytest.approx(r, abs=1e-6), (o, tr.reward, r)
    assert tr.discount == pytest.approx(d, abs=1e-6), (o, tr.discount, d)


def test_one_step_termination():
  # rewards 1, 2, 3; step 3 is a true terminal: its discount is 0.
  _check(_run_adder([1.0, 2.0, 3.0], terminal=True, n=1), [
      (0, 1.0, 0.9, 1), (1, 2.0, 0.9, 2), (2, 3.0, 0.0, 3)])


def test_one_step_truncation_bootstraps():
  _check(_run_adder([1.0, 2.0, 3.0], terminal=False, n=1), [
      (0, 1.0, 0.9, 1), (1, 2.0, 0.9, 2), (2, 3.0, 0.9, 3)])


def test_five_step_termination_with_short_tails():
  # 7 rewards 1..7, terminal at step 7, n = 5, gamma = 0.9.
  # o0: 1 + .9*2 + .81*3 + .729*4 + .6561*5 = 1 + 1.8 + 2.43 + 2.916 + 3.2805 = 11.4265, d = .9**5 = .59049 -> o5
  # o1: 2 + .9*3 + .81*4 + .729*5 + .6561*6 = 2 + 2.7 + 3.24 + 3.645 + 3.9366 = 15.5216, d = .59049 -> o6
  # o2: 3 + 3.6 + 4.05 + 4.374 + .6561*7 = 15.024 + 4.5927 = 19.6167, d = .59049 * 0 = 0 -> o7 (terminal)
  # o3: 4 + 4.5 + 4.86 + .729*7 = 13.36 + 5.103 = 18.463, d = 0 -> o7
  # o4: 5 + 5.4 + .81*7 = 10.4 + 5.67 = 16.07, d = 0; o5: 6 + 6.3 = 12.3, d = 0; o6: 7, d = 0.
  _check(_run_adder([1, 2, 3, 4, 5, 6, 7], terminal=True, n=5), [
      (0, 11.4265, 0.59049, 5), (1, 15.5216, 0.59049, 6), (2, 19.6167, 0.0, 7), (3, 18.463, 0.0, 7),
      (4, 16.07, 0.0, 7), (5, 12.3, 0.0, 7), (6, 7.0, 0.0, 7)])


def test_five_step_truncation_short_tails_keep_gamma_power():
  # Same rewards, truncated at step 7 (discount 1): the tails bootstrap with gamma**m, m = 4, 3, 2, 1.
  _check(_run_adder([1, 2, 3, 4, 5, 6, 7], terminal=False, n=5), [
      (0, 11.4265, 0.59049, 5), (1, 15.5216, 0.59049, 6), (2, 19.6167, 0.59049, 7), (3, 18.463, 0.6561, 7),
      (4, 16.07, 0.729, 7), (5, 12.3, 0.81, 7), (6, 7.0, 0.9, 7)])


def test_episode_shorter_than_n():
  # 2 rewards (1, 2), terminal: o0: 1 + .9*2 = 2.8, d = 0; o1: 2, d = 0.
  _check(_run_adder([1.0, 2.0], terminal=True, n=5), [(0, 2.8, 0.0, 2), (1, 2.0, 0.0, 2)])


def test_adder_save_restore_mid_episode():
  steps = _episode([1, 2, 3, 4, 5, 6, 7], terminal=False)
  full = _run_adder([1, 2, 3, 4, 5, 6, 7], terminal=False, n=5)
  first = []
  adder = NStepAdder(first.append, 5, GAMMA)
  adder.add_first(steps[0])
  for k, ts in enumerate(steps[1:4]):
    adder.add(np.array([float(k)], np.float32), ts)
  state = adder.save()
  second = []
  resumed = NStepAdder(second.append, 5, GAMMA)
  resumed.restore(state)
  for k, ts in enumerate(steps[4:], start=3):
    resumed.add(np.array([float(k)], np.float32), ts)
  for a, b in zip(full, first + second):
    for x, y in zip(a, b):
      np.testing.assert_allclose(x, y)
  assert len(full) == len(first + second)


def _tr(i):
  return types.Transition(np.full(2, i, np.float32), np.full(1, i, np.float32), np.float32(i), np.float32(1),
                          np.full(2, i + 1, np.float32))


def test_buffer_wraps_around_and_samples_only_written_slots():
  buffer = ReplayBuffer(capacity=4, obs_dim=2, act_dim=1, seed=0)
  data_before = [id(a) for a in buffer._data]
  for i in range(3):
    buffer.add(_tr(i))
  assert len(buffer) == 3
  assert set(buffer.sample(200).reward.tolist()) == {0.0, 1.0, 2.0}  # slot 3 is never sampled before it is written
  for i in range(3, 7):
    buffer.add(_tr(i))
  assert len(buffer) == 4
  assert set(buffer.sample(400).reward.tolist()) == {3.0, 4.0, 5.0, 6.0}  # 0, 1, 2 were overwritten
  assert [id(a) for a in buffer._data] == data_before  # preallocated once, never reallocated
  batch = buffer.sample(5)
  assert batch.observation.shape == (5, 2) and batch.action.shape == (5, 1) and batch.reward.shape == (5,)


def test_buffer_sampling_is_reproducible_and_restorable():
  def filled(seed):
    b = ReplayBuffer(10, 2, 1, seed=seed)
    for i in range(10):
      b.add(_tr(i))
    return b
  a, b = filled(1), filled(1)
  np.testing.assert_array_equal(a.sample(32).reward, b.sample(32).reward)
  state = a.save()
  c = ReplayBuffer(10, 2, 1, seed=99)
  c.restore(state)
  np.testing.assert_array_equal(a.sample(32).reward, c.sample(32).reward)
  with pytest.raises(ValueError, match="capacity"):
    ReplayBuffer(11, 2, 1).restore(state)


def test_rate_limiter_schedule():
  limiter = RateLimiter(updates_per_insert=0.5, min_replay_size=3)
  due = [limiter.total_updates_due(n) for n in range(1, 9)]
  # none before 3 inserts; then floor((n - 2) * 0.5): n=3 -> 0, 4 -> 1, 5 -> 1, 6 -> 2, 7 -> 2, 8 -> 3
  assert due == [0, 0, 0, 1, 1, 2, 2, 3]
  assert limiter.updates_due(8, 1) == 2
  spi = RateLimiter.from_samples_per_insert(32, batch_size=256, min_replay_size=1)
  assert spi.updates_per_insert == 0.125 and spi.total_updates_due(8) == 1
  with pytest.raises(ValueError):
    RateLimiter(0.0, 1)
