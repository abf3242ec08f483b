import csv
import io

import numpy as np
import pytest

from sdpg_control import core, counting, environment_loop, loggers
from sdpg_control.replay import NStepAdder, ReplayBuffer
from sdpg_control.testing import fakes


class _Actor(core.Actor):
  def __init__(self, adder=None):
    self._adder = adder
    self.updates = 0

  def select_action(self, observation):
    return np.zeros(2, np.float32)

  def observe_first(self, timestep):
    if self._adder:
      self._adder.add_first(timestep)

  def observe(self, action, next_timestep):
    if self._adder:
      self._adder.add(action, next_timestep)

  def update(self):
    self.updates += 1


def test_episode_return_is_sum_of_rewards_and_counts():
  env = fakes.FakeEnvironment(rewards=[1.0, -2.0, 0.5, 4.0], episode_length=4)
  counter = counting.Counter()
  actor = _Actor()
  loop = environment_loop.EnvironmentLoop(env, actor, counter=counter, label="train")
  results = loop.run(num_episodes=2)
  assert [r["episode_return"] for r in results] == [3.5, 3.5]  # 1 - 2 + 0.5 + 4
  assert results[-1]["train_steps"] == 8 and results[-1]["train_episodes"] == 2
  assert actor.updates == 8


def test_evaluation_loop_adds_nothing_to_replay():
  buffer = ReplayBuffer(100, 3, 2)
  train_actor = _Actor(NStepAdder(buffer.add, 1, 0.99))
  eval_actor = _Actor(adder=None)
  env = fakes.FakeEnvironment(episode_length=5)
  environment_loop.EnvironmentLoop(env, train_actor, label="train").run(num_episodes=1)
  assert len(buffer) == 5
  evaluation = environment_loop.EnvironmentLoop(env, eval_actor, label="eval", should_update=False)
  evaluation.run(num_episodes=3)
  assert len(buffer) == 5 and eval_actor.updates == 0


def test_csv_logger_columns_append_and_widen(tmp_path):
  logger = loggers.CSVLogger(str(tmp_path), "train")
  logger.write({"step": 1, "loss": np.float32(0.5)})
  logger.write({"step": 2})
  logger.close()
  again = loggers.CSVLogger(str(tmp_path), "train")  # a resumed run appends under the same header
  again.write({"step": 4, "loss": 0.25})
  again.write({"step": 5, "surprise": 1.0})  # a new metric (a newer version resuming): the header widens once
  again.write({"step": 6, "loss": 0.125, "surprise": 2.0})
  again.close()
  lines = (tmp_path / "train.csv").read_text().splitlines()
  assert lines[0] == "step,loss,surprise"
  rows = list(csv.DictReader(open(tmp_path / "train.csv")))
  assert [r["step"] for r in rows] == ["1", "2", "4", "5", "6"]
  assert [r["loss"] for r in rows] == ["0.5", "", "0.25", "", "0.125"]
  assert [r["surprise"] for r in rows] == ["", "", "", "1.0", "2.0"]


def test_time_filter_and_dispatcher():
  clock = iter([0.0, 0.5, 1.2, 1.3, 2.5]).__next__
  out = io.StringIO()
  rows = []

  class _List(loggers.Logger):
    def write(self, data):
      rows.append(dict(data))

  logger = loggers.Dispatcher([loggers.TimeFilter(loggers.TerminalLogger("train", out), 1.0, clock=clock), _List()])
  for i in range(5):
    logger.write({"step": i})
  assert len(rows) == 5
  printed = out.getvalue().strip().splitlines()
  assert printed == ["[Train] Step = 0", "[Train] Step = 2", "[Train] Step = 4"]


def test_default_logger_writes_csv_and_prints(tmp_path, capsys):
  logger = loggers.make_default_logger("eval", str(tmp_path), time_delta=0.0)
  logger.write({"env_steps": 10, "return_mean": 1.5})
  logger.close()
  assert (tmp_path / "eval.csv").read_text().splitlines() == ["env_steps,return_mean", "10,1.5"]
  assert "[Eval] Env Steps = 10 | Return Mean = 1.500" in capsys.readouterr().out


def test_run_episodes_counts_saturated_action_components():
  from sdpg_control import evaluation
  env = fakes.FakeEnvironment(act_dim=3, episode_length=4)
  # Components 0.999 and -1.0 are beyond 0.995 (tanh' = 1 - a^2 < 0.01), 0.5 is not: 2 of 3 in every step.
  policy = lambda params, key, o: np.array([0.999, 0.5, -1.0], np.float32)
  episodes = evaluation.run_episodes(env, policy, None, num_episodes=2, discount=0.99, seed=0)
  assert episodes["saturated_fraction"] == pytest.approx(2 / 3)
  assert episodes["lengths"].tolist() == [4, 4]


@pytest.mark.parametrize("terminal", [False, True])
def test_run_episodes_keeps_the_last_state_and_the_discount_left(terminal):
  from sdpg_control import evaluation
  # rewards 1, 2, 4 over a 3-step episode, discount 0.5: G_0 = 1 + 0.5 * 2 + 0.25 * 4 = 3. A truncation (d = 1)
  # leaves 0.5^3 = 0.125 of the discount for the rest; a termination (d_3 = 0) leaves 0.
  env = fakes.FakeEnvironment(rewards=[1.0, 2.0, 4.0], episode_length=3, terminal=terminal)
  policy = lambda params, key, o: o[:2] * 0.1  # a = 0.1 k at the observation [k, k, k]
  episodes = evaluation.run_episodes(env, policy, None, num_episodes=2, discount=0.5, seed=0)
  assert episodes["discounted_returns"].tolist() == [3.0, 3.0]
  assert episodes["tail_factors"].tolist() == ([0.0, 0.0] if terminal else [0.125, 0.125])
  np.testing.assert_array_equal(episodes["last_observations"], np.full((2, 3), 3.0, np.float32))  # step 3's
  np.testing.assert_allclose(episodes["last_actions"], np.full((2, 2), 0.3), rtol=1e-6)


def test_bootstrapped_returns_and_state_means_by_hand():
  from sdpg_control import evaluation
  from sdpg_control.experiments.builder import ReturnDistribution
  # Categorical: atoms [0, 10, 20], probs [0.5, 0.5, 0] -> mean 5; [0, 0.5, 0.5] -> 15.
  cat = ReturnDistribution(probs=np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5]]), atoms=np.array([0.0, 10.0, 20.0]))
  np.testing.assert_allclose(evaluation.state_means(cat), [5.0, 15.0])
  # Samples: mean of [1, 2, 6] = 3, of [4, 4, 4] = 4.
  samples = ReturnDistribution(samples=np.array([[1.0, 2.0, 6.0], [4.0, 4.0, 4.0]]))
  np.testing.assert_allclose(evaluation.state_means(samples), [3.0, 4.0])
  # G_0 + f_T V(s_T): 3 + 0.125 * 8 = 4; a terminated episode keeps its sum: 5 + 0 * 100 = 5.
  np.testing.assert_allclose(evaluation.bootstrapped_returns([3.0, 5.0], [0.125, 0.0], [8.0, 100.0]), [4.0, 5.0])


def test_critic_report_compares_with_the_bootstrapped_returns_too():
  from risk import RiskMeasure
  from sdpg_control import evaluation
  from sdpg_control.experiments.builder import ReturnDistribution
  # Two start states, each predicting 10 or 20 with equal weight: pooled mean 15, CVaR-0.5 of each state 10.
  dist = ReturnDistribution(probs=np.array([[0.5, 0.5], [0.5, 0.5]]), atoms=np.array([10.0, 20.0]))
  cvar = RiskMeasure("cvar", 0.5)
  truncated, boot = np.array([8.0, 16.0]), np.array([10.0, 20.0])  # the rest past the limit: +2 and +4
  report = evaluation.critic_report(dist, truncated, [cvar], bootstrapped=boot)
  assert report["monte_carlo_discounted_mean"] == 12.0 and report["monte_carlo_bootstrapped_mean"] == 15.0
  assert report[f"monte_carlo_{cvar}"] == pytest.approx(8.0)               # the worse half of [8, 16]
  assert report[f"monte_carlo_bootstrapped_{cvar}"] == pytest.approx(10.0)  # of [10, 20]
  # W1 of the pooled prediction {10: 0.5, 20: 0.5} against {8, 16}: |10 - 8| / 2 + |20 - 16| / 2 = 3; against
  # {10, 20}: 0.
  assert report["w1_predicted_vs_monte_carlo"] == pytest.approx(3.0)
  assert report["w1_predicted_vs_bootstrapped"] == pytest.approx(0.0)
  assert "monte_carlo_bootstrapped_mean" not in evaluation.critic_report(dist, truncated, [cvar])


def test_pooled_view_is_the_measure_of_the_mixture_not_the_mean_of_each_state():
  from risk import RiskMeasure
  from sdpg_control import evaluation
  from sdpg_control.experiments.builder import ReturnDistribution
  cvar = RiskMeasure("cvar", 0.1)
  # Two states, one certain of 0, one of 10: each state's CVaR-0.1 is its value, their mean 5; the pool is {0: 0.5,
  # 10: 0.5}, whose lowest 10% lies in 0: CVaR-0.1 0. The Monte-Carlo returns from those states, {0, 10}, have
  # CVaR-0.1 0 too, so the pooled view is the one that matches an exact critic.
  cat = ReturnDistribution(probs=np.array([[1.0, 0.0], [0.0, 1.0]]), atoms=np.array([0.0, 10.0]))
  samples = ReturnDistribution(samples=np.array([[0.0, 0.0], [10.0, 10.0]]))
  for dist in (cat, samples):
    report = evaluation.critic_report(dist, np.array([0.0, 10.0]), [cvar])
    assert report[f"predicted_{cvar}"] == pytest.approx(5.0)
    assert report[f"predicted_pooled_{cvar}"] == pytest.approx(0.0, abs=1e-5)
    assert report[f"monte_carlo_{cvar}"] == pytest.approx(0.0, abs=1e-5)
  # A state's own spread stays in the pool: samples [2, 4] and [6, 8]: pooled [2, 4, 6, 8], CVaR-0.5 = (2 + 4) / 2 = 3
  # (each state's CVaR-0.5: 2 and 6, mean 4).
  spread = ReturnDistribution(samples=np.array([[2.0, 4.0], [6.0, 8.0]]))
  assert evaluation.pooled_view(spread, RiskMeasure("cvar", 0.5)) == pytest.approx(3.0)
  assert np.mean(evaluation.critic_view(spread, RiskMeasure("cvar", 0.5))) == pytest.approx(4.0)


def test_episode_recorder_keeps_first_observation_action_and_discounted_return():
  from sdpg_control import evaluation
  # rewards 1, 2, 4 over a 3-step episode, discount 0.5: 1 + 0.5 * 2 + 0.25 * 4 = 3
  env = fakes.FakeEnvironment(rewards=[1.0, 2.0, 4.0], episode_length=3)
  recorder = evaluation.EpisodeRecorder(_Actor(), discount=0.5)
  environment_loop.EnvironmentLoop(env, recorder, should_update=False).run(num_episodes=2)
  assert recorder.discounted_returns == [3.0, 3.0]
  assert len(recorder.first_observations) == 2 and len(recorder.first_actions) == 2
  np.testing.assert_array_equal(recorder.first_observations[0], np.zeros(3, np.float32))  # observation of step 0
  # The rest past the truncation: 0.5^3 = 0.125 of the discount left, at the observation of step 3.
  assert recorder.tail_factors == [0.125, 0.125] and len(recorder.last_actions) == 2
  np.testing.assert_array_equal(recorder.last_observations[1], np.full(3, 3.0, np.float32))
  recorder.clear()
  assert recorder.first_observations == [] and recorder.discounted_returns == [] and recorder.tail_factors == []
