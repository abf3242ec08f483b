"""Fused learner updates (issue 18): K updates in one jitted ``lax.scan`` call compute what K ``step()`` calls do."""
import csv
import dataclasses

import jax
import numpy as np
import pytest

import agents
import risk
from agents.d4pg import D4PGBuilder, D4PGConfig
from agents.sdpg import SDPGBuilder, SDPGConfig
from sdpg_control.experiments import Experiment, ExperimentConfig
from sdpg_control.testing import agents as agent_testing

# one generator (the recipe has two): the fused scan and the delay do not depend on it, and the twin runs twice the
# critic; the twin variant is its own case
SDPG_TINY = SDPGConfig(policy_hidden_sizes=(16, 16), critic_hidden_sizes=(16, 12), num_samples=7, batch_size=8,
                       num_critics=1)
D4PG_TINY = D4PGConfig(policy_hidden_sizes=(16, 16), critic_hidden_sizes=(16, 16), num_atoms=11, vmin=-10.0,
                       vmax=10.0, batch_size=8, target_update_period=2)
BUILDERS = {"sdpg": lambda: SDPGBuilder(SDPG_TINY), "d4pg": lambda: D4PGBuilder(D4PG_TINY),
            # the smoothing noise is one more host-drawn array per batch, stacked with the rest
            "sdpg_smoothed": lambda: SDPGBuilder(dataclasses.replace(SDPG_TINY, target_policy_noise=0.2)),
            "sdpg_twin": lambda: SDPGBuilder(dataclasses.replace(SDPG_TINY, num_critics=2)),
            # TD3's policy delay: a lax.cond inside the scanned update
            "sdpg_delayed": lambda: SDPGBuilder(dataclasses.replace(SDPG_TINY, policy_delay=2)),
            # the three together (the recipe's twin generators, TD3's smoothing and delay): the CI case
            "sdpg_twin_smoothed_delayed": lambda: SDPGBuilder(dataclasses.replace(
                SDPG_TINY, num_critics=2, target_policy_noise=0.2, policy_delay=2)),
            "d4pg_delayed": lambda: D4PGBuilder(dataclasses.replace(D4PG_TINY, policy_delay=2))}


def _learner(agent, measure="cvar0.25", updates_per_call=1):
  spec = agent_testing.fake_spec()
  builder = BUILDERS[agent]()
  learner = builder.make_learner(spec, risk.parse(measure), 0,
                                 agent_testing.batch_sampler(spec, builder.config.batch_size))
  learner.updates_per_call = updates_per_call
  return learner


def _assert_trees_close(a, b):
  for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
    np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=2e-5, atol=1e-6)


# CI runs the combined SDPG case and D4PG with the delay (the lax.cond path and the plain one both run: 7 updates
# at delay 2); the single-option cases run with -m slow (the CI budget: they took 16-31 s apiece on 2 busy cores).
@pytest.mark.parametrize("agent", ["sdpg_twin_smoothed_delayed", "d4pg_delayed"] + [
    pytest.param(agent, marks=pytest.mark.slow) for agent in ("sdpg", "d4pg", "sdpg_smoothed", "sdpg_twin", "sdpg_delayed")])
def test_fused_updates_equal_single_steps(agent):
  single, fused = _learner(agent), _learner(agent, updates_per_call=3)
  singles = [single.step() for _ in range(3)]
  rest = single.step_many(4)            # K = 1: one step() per update, stacked
  metrics = fused.step_many(7)          # 7 = 2 * 3 + 1: two fused calls and a single one
  _assert_trees_close(single.state, fused.state)
  assert int(fused.state.steps) == 7
  for key in singles[0]:
    assert metrics[key].shape == (7,) and rest[key].shape == (4,), key
    np.testing.assert_allclose(metrics[key], [float(m[key]) for m in singles] + list(rest[key]), rtol=2e-5,
                               atol=1e-6, err_msg=key)
  # The diagnostics see the last update's batch, as after single steps.
  for key, value in single.diagnose().items():
    np.testing.assert_allclose(float(fused.diagnose()[key]), float(value), rtol=1e-4, atol=1e-6, err_msg=key)
  # Two compiled functions whatever the count: one fused (K), one single.
  fused.step_many(5)
  assert fused._fused_update._cache_size() == 1 and fused._update._cache_size() == 1
  assert fused.step_many(0) == {}


def test_updates_per_call_refuses_bad_values():
  learner = _learner("d4pg")
  for bad in (0, -2, 1.5, True):
    with pytest.raises(ValueError, match=f"updates_per_call = {bad!r} is not allowed"):
      learner.updates_per_call = bad
  with pytest.raises(ValueError, match="updates_per_call"):
    ExperimentConfig(task="cartpole_balance", updates_per_call=0)


def test_resolved_updates_per_call_is_the_updates_per_agent_step(tmp_path):
  # The recipe: 1 update per frame, no action repeat -> 1 per agent step.
  assert ExperimentConfig(task="cartpole_balance").resolved_updates_per_call == 1
  # 1 update per frame x action repeat 2 = 2 updates per agent step; 0.125 x 2 = 0.25 -> 1 (never 0).
  assert ExperimentConfig(task="cartpole_balance", action_repeat=2).resolved_updates_per_call == 2
  assert ExperimentConfig(task="cartpole_balance", action_repeat=2,
                          updates_per_frame=0.125).resolved_updates_per_call == 1
  assert ExperimentConfig(task="cartpole_balance", updates_per_call=4).resolved_updates_per_call == 4
  experiment = Experiment(ExperimentConfig(task="cartpole_balance", agent="sdpg", num_steps=10, time_limit=1.0,
                                           action_repeat=2),
                          agents.make_builder("sdpg", SDPG_TINY), str(tmp_path), progress=False)
  assert experiment.learner.updates_per_call == 2


def _run(workdir, updates_per_call, donate_state=True):
  config = ExperimentConfig(task="cartpole_balance", agent="d4pg", num_steps=200, eval_every=10 ** 6,
                            eval_episodes=1, min_replay_size=20, checkpoint_every=10 ** 6, time_limit=1.0,
                            learner_log_every=5, action_repeat=2, updates_per_frame=1.5,
                            updates_per_call=updates_per_call)
  experiment = Experiment(config, agents.make_builder("d4pg", D4PG_TINY), str(workdir), progress=False)
  assert experiment.learner.donate_state            # the loop's default
  experiment.learner.donate_state = donate_state
  experiment.run()
  experiment._logs["learner"].close()
  with open(workdir / "learner.csv", newline="") as f:
    return experiment, list(csv.DictReader(f))


def test_experiment_with_fused_updates_trains_and_logs_as_single_updates(tmp_path):
  # 1.5 updates per frame at action repeat 2: 3 due per agent step, fused as one call of 2 and one single; rows
  # every 5 updates split the fused groups, so each row is still its own update's metrics.
  single, single_rows = _run(tmp_path / "single", 1)
  fused, fused_rows = _run(tmp_path / "fused", 2)
  assert fused.learner.updates_per_call == 2
  assert fused.counter.get("learner_steps") == single.counter.get("learner_steps") > 0
  _assert_trees_close(single.learner.state, fused.learner.state)
  assert [r["learner_steps"] for r in fused_rows] == [r["learner_steps"] for r in single_rows]
  assert [int(r["learner_steps"]) % 5 for r in fused_rows] == [0] * len(fused_rows)
  for a, b in zip(single_rows, fused_rows):
    np.testing.assert_allclose(float(b["critic_loss"]), float(a["critic_loss"]), rtol=1e-4, atol=1e-6)


class _CountingLearner:
  """Records the size of each step_many call; its metrics are the update's index."""

  def __init__(self):
    self.calls, self.done = [], 0

  def step_many(self, n):
    self.calls.append(n)
    self.done += n
    return {"loss": np.arange(self.done - n + 1, self.done + 1, dtype=np.float32)}


class _Rows:
  def __init__(self):
    self.rows = []

  def write(self, row):
    self.rows.append(row)


def _learning_actor(update_period, updates_per_insert=1.0, log_every=1000):
  from sdpg_control import counting
  from sdpg_control.experiments.run_experiment import LearningActor
  from sdpg_control.replay import RateLimiter
  learner, counter, rows = _CountingLearner(), counting.Counter(), _Rows()
  actor = LearningActor(None, learner, RateLimiter(updates_per_insert, 4), counter, rows, log_every, update_period)
  return actor, learner, counter, rows


def test_update_period_runs_the_due_updates_every_p_inserts():
  # min replay 4, 1 update per insert: after insert i >= 4, i - 3 updates are owed. With P = 3 they run at inserts
  # 6, 9, 12: 3, then 3, then 3 updates (the replay ratio is unchanged; only when they run).
  actor, learner, counter, _ = _learning_actor(update_period=3)
  for _ in range(12):
    counter.increment(inserts=1)
    actor.update()
  assert learner.calls == [3, 3, 3] and counter.get("learner_steps") == 9
  actor, learner, counter, _ = _learning_actor(update_period=1)
  for _ in range(12):
    counter.increment(inserts=1)
    actor.update()
  assert learner.calls == [1] * 9


def test_learner_rows_split_the_due_updates_at_the_log_step():
  # 2 updates per insert, a row every 3 updates, warm-up 4: inserts 4, 5, 6 owe 2 updates each, run as 2 | 1 + 1 | 2
  # (insert 5's pair split at update 3, where a row is written; insert 6's pair ends at 6, another row), and each
  # row holds its own update's metrics.
  actor, learner, counter, rows = _learning_actor(update_period=1, updates_per_insert=2.0, log_every=3)
  for _ in range(6):
    counter.increment(inserts=1)
    actor.update()
  assert learner.calls == [2, 1, 1, 2]
  assert [(r["learner_steps"], r["loss"]) for r in rows.rows] == [(3, 3.0), (6, 6.0)]


@pytest.mark.parametrize("agent", ["sdpg_twin_smoothed_delayed", "d4pg_delayed"])
def test_donated_state_gives_the_same_updates(agent):
  """donate_state=True computes the same state and metrics, single and fused; a checkpoint taken before later
  updates stays intact, and an array taken from the state before an update is deleted by it (the documented cost)."""
  plain, donating = _learner(agent, updates_per_call=2), _learner(agent, updates_per_call=2)
  donating.donate_state = True
  kept = donating.get_variables(["policy"])[0]
  for learner in (plain, donating):
    learner.step()
    learner.step_many(5)                 # 5 = 2 * 2 + 1: two fused calls and a single one
  _assert_trees_close(plain.state, donating.state)
  leaf = jax.tree_util.tree_leaves(kept)[0]
  assert leaf.is_deleted()
  saved = donating.save()
  before = [np.array(x) for x in jax.tree_util.tree_leaves(saved)]
  donating.step_many(3)
  for x, y in zip(jax.tree_util.tree_leaves(saved), before):
    np.testing.assert_array_equal(x, y)
  donating.restore(saved)                # the restored state is the learner's own copy
  donating.step()
  for x, y in zip(jax.tree_util.tree_leaves(saved), before):
    np.testing.assert_array_equal(x, y)
  with pytest.raises(ValueError, match="donate_state = 1 is not allowed"):
    donating.donate_state = 1


def test_experiment_with_donated_state_trains_as_without(tmp_path):
  """The training loop's default (donating updates, the actor reading the variables at every action, evaluation
  and the learner rows in between) gives the same run as plain updates."""
  plain, plain_rows = _run(tmp_path / "plain", 2, donate_state=False)
  donated, donated_rows = _run(tmp_path / "donated", 2)
  _assert_trees_close(plain.learner.state, donated.learner.state)
  assert [r["critic_loss"] for r in plain_rows] == [r["critic_loss"] for r in donated_rows]
  assert (tmp_path / "plain" / "eval.csv").read_text() == (tmp_path / "donated" / "eval.csv").read_text()
