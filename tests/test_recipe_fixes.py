"""The learning-recipe fixes: no irreversible tanh saturation, the unclipped action stored, frames as the unit,
old run folders read or refused, the SDPG critic's initial push, and a diverging run that stops cleanly."""
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import agents
import risk
from agents.d4pg import D4PGConfig
from agents.d4pg import losses as d4pg_losses
from agents.d4pg.networks import make_networks as d4pg_networks
from agents.sdpg import SDPGConfig
from agents.sdpg import losses as sdpg_losses
from agents.sdpg.networks import make_networks as sdpg_networks
from sdpg_control import checkpointing, counting, environment_loop, policies, saturation
from sdpg_control.experiments import Experiment, ExperimentConfig
from sdpg_control.experiments import config as experiment_config
from sdpg_control.experiments.run_experiment import DivergenceError
from sdpg_control.replay import NStepAdder, ReplayBuffer
from sdpg_control.testing import agents as agent_testing
from sdpg_control.testing import fakes

SDPG_TINY = SDPGConfig(policy_hidden_sizes=(16, 16), critic_hidden_sizes=(16, 12), num_samples=7, batch_size=8)
D4PG_TINY = D4PGConfig(policy_hidden_sizes=(16, 16), critic_hidden_sizes=(16, 16), num_atoms=11, vmin=-10.0,
                       vmax=10.0, batch_size=8)


def test_pre_tanh_penalty_by_hand():
  # bound 3: |u| = 4, 2.5, 5 exceed it by 1, 0, 2 -> 1 + 0 + 4 = 5; the second row is inside: 0.
  u = jnp.array([[4.0, -2.5, -5.0], [0.5, -3.0, 2.9]])
  np.testing.assert_allclose(saturation.pre_tanh_penalty(u, 3.0), [5.0, 0.0])


def test_pre_tanh_metrics_by_hand():
  # float32 tanh(10) is exactly 1 (dead gradient), tanh(3) is not: 1 of 4 components at the bound.
  u = jnp.array([[10.0, 3.0], [-1.0, 0.0]])
  m = {"actions_at_bound": saturation.actions_at_bound(u), **saturation.pre_tanh_percentiles(u)}
  assert float(m["actions_at_bound"]) == 0.25
  assert float(m["pre_tanh_p50"]) == pytest.approx(2.0)  # median of 0, 1, 3, 10
  assert float(m["pre_tanh_p99"]) == pytest.approx(3.0 + 0.97 * 7.0)  # 99th: 3 + (3 * 0.99 - 2) * (10 - 3)


def _saturate(policy_params, value):
  """Sets the policy head's bias to ``value``: every pre-tanh output is about ``value``."""
  return jax.tree_util.tree_map_with_path(
      lambda path, x: jnp.full_like(x, value) if "policy_head" in str(path) and "'b'" in str(path) else x,
      policy_params)


@pytest.mark.parametrize("agent", ["d4pg", "sdpg"])
def test_a_saturated_policy_gets_a_gradient_back_only_with_the_penalty(agent):
  spec = agent_testing.fake_spec()
  o = agent_testing.random_transitions(spec, 8).observation
  grads = {}
  for penalty in (0.0, 1.0):
    if agent == "d4pg":
      config = D4PGConfig(**{**D4PG_TINY.__dict__, "pre_tanh_penalty": penalty})
      nets = d4pg_networks(spec, config)
      actor = d4pg_losses.make_losses(nets, config, risk.parse("neutral")).actor
      call = lambda p, c: actor(p, c, o)
    else:
      config = SDPGConfig(**{**SDPG_TINY.__dict__, "pre_tanh_penalty": penalty})
      nets = sdpg_networks(spec, config)
      actor = sdpg_losses.make_losses(nets, config, risk.parse("neutral")).actor
      q = jax.random.normal(jax.random.PRNGKey(2), (8, 7, 1))
      call = lambda p, c: actor(p, c, o, q)
    policy_params = _saturate(nets.policy_init(jax.random.PRNGKey(0)), 12.0)  # tanh(12) == 1 in float32
    critic_params = nets.critic_init(jax.random.PRNGKey(1))
    (_, aux), g = jax.value_and_grad(call, has_aux=True)(policy_params, critic_params)
    assert float(aux["actions_at_bound"]) == 1.0
    grads[penalty] = g["policy_head"]["b"]
  np.testing.assert_array_equal(grads[0.0], 0.0)   # without the penalty the gradient is dead for good
  # with it: d/du of relu(u - 3)^2 = 2 * 9 = 18 per transition and component, averaged over the batch -> 18
  # (u is 12 plus the near-zero head weights times the torso features, hence the tolerance)
  np.testing.assert_allclose(grads[1.0], 18.0, rtol=1e-3)


@pytest.mark.parametrize("agent", ["d4pg", "sdpg"])
def test_the_actor_gradient_is_the_dpg_chain_rule(agent):
  # The actors read the critic at a stop-gradiented action (no second-order pass); their gradient must still be the
  # DPG's: d loss / d theta = (1 / B) sum_b (d pi(o_b) / d theta)^T (-clip(d rho / d a at a = pi(o_b))), plus the
  # penalty's, with d rho / d a taken from the critic alone and clipped to an L2 norm (1, the recipe's, for D4PG;
  # 0.1 for SDPG's tiny critic), some rows above it.
  # rlax's dpg_loss picks its stop-gradiented target with a lax.select, so autodiff kept the unpicked branch's
  # second-order path live; reading the critic at stop_gradient(a) drops it without changing the gradient.
  spec = agent_testing.fake_spec()
  o = agent_testing.random_transitions(spec, 8).observation
  measure = risk.parse("cvar0.25")
  if agent == "d4pg":
    nets = d4pg_networks(spec, D4PG_TINY)
    losses = d4pg_losses.make_losses(nets, D4PG_TINY, measure)
    config, call = D4PG_TINY, lambda p, c: losses.actor(p, c, o)   # dqda_clipping 1 (the recipe's)
  else:
    config = SDPGConfig(**{**SDPG_TINY.__dict__, "dqda_clipping": 0.1})   # its tiny critic's gradients are small
    nets = sdpg_networks(spec, config)
    losses = sdpg_losses.make_losses(nets, config, measure)
    q = jax.random.normal(jax.random.PRNGKey(2), (8, 7, 1))
    call = lambda p, c: losses.actor(p, c, o, q)
  policy_params = nets.policy_init(jax.random.PRNGKey(0))
  critic_params = nets.critic_init(jax.random.PRNGKey(1))
  g = jax.grad(lambda p: call(p, critic_params)[0])(policy_params)
  dqda = (losses.action_gradients(policy_params, critic_params, o)[0] if agent == "d4pg" else
          losses.action_gradients(policy_params, critic_params, o, q)[0])              # [B, A]
  norm = jnp.linalg.norm(dqda, axis=-1, keepdims=True)
  assert 0 < int(jnp.sum(norm > config.dqda_clipping)) < o.shape[0]
  dqda = dqda * jnp.minimum(1.0, config.dqda_clipping / norm)   # rlax clips each row to that L2 norm
  _, pull = jax.vjp(lambda p: nets.policy_pre_tanh(p, o), policy_params)
  u = nets.policy_pre_tanh(policy_params, o)
  penalty = jax.grad(lambda u: jnp.mean(config.pre_tanh_penalty * saturation.pre_tanh_penalty(u, config.pre_tanh_bound)))(u)
  expected = pull(-(1.0 - jnp.tanh(u) ** 2) * dqda / o.shape[0] + penalty)[0]
  for got, want in zip(jax.tree_util.tree_leaves(g), jax.tree_util.tree_leaves(expected)):
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-7)


def test_behaviour_policy_returns_the_unclipped_action_and_replay_stores_it():
  policy = policies.behaviour_policy(lambda params, o: jnp.full((2,), 0.9), sigma=1.0)
  key = jax.random.PRNGKey(0)
  action = np.asarray(policy(None, key, None))
  expected = 0.9 + np.asarray(jax.random.normal(key, (2,)))
  np.testing.assert_allclose(action, expected, rtol=1e-6)
  assert np.max(np.abs(action)) > 1.0  # this key's noise pushes past the bound (checked, not assumed)
  buffer = ReplayBuffer(10, 3, 2)
  adder = NStepAdder(buffer.add, 1, 0.99)
  env = fakes.FakeEnvironment(obs_dim=3, act_dim=2, episode_length=2)
  adder.add_first(env.reset())
  adder.add(action, env.step(action))  # the environment's wrapper clips what it applies; replay keeps this
  np.testing.assert_allclose(buffer.sample(1).action[0], action)


def test_loop_counts_frames():
  env = fakes.FakeEnvironment(episode_length=5)
  counter = counting.Counter()

  class Still:
    def select_action(self, o): return np.zeros(2, np.float32)
    def observe_first(self, t): pass
    def observe(self, a, t): pass
    def update(self): pass

  loop = environment_loop.EnvironmentLoop(env, Still(), counter, frames_per_step=2)
  result = loop.run_episode()
  assert result["episode_length"] == 10 and counter.get("train_steps") == 10  # 5 agent steps x 2 frames
  with pytest.raises(ValueError, match="frames_per_step"):
    environment_loop.EnvironmentLoop(env, Still(), frames_per_step=0)


def _tiny_experiment(workdir, **overrides):
  config = ExperimentConfig(**{"task": "cartpole_balance", "agent": "d4pg", "num_steps": 400, "eval_every": 200,
                               "eval_episodes": 1, "min_replay_size": 20, "checkpoint_every": 100,
                               "time_limit": 1.0, "learner_log_every": 10, **overrides})
  return Experiment(config, agents.make_builder("d4pg", D4PG_TINY), str(workdir), progress=False)


def test_experiment_counts_frames_and_the_ratio_per_frame(tmp_path):
  # cartpole_balance for 1 s = 100 frames per episode; action repeat 2 -> 50 agent steps (inserts) per episode.
  exp = _tiny_experiment(tmp_path, action_repeat=2, updates_per_frame=0.5)
  exp.run()
  rows = open(tmp_path / "train.csv").read().splitlines()
  header = rows[0].split(",")
  lengths = [int(float(r.split(",")[header.index("episode_length")])) for r in rows[1:]]
  assert lengths == [100] * 4 and exp.counter.get("train_steps") == 400
  # 400 frames = 200 inserts; updates per insert = 0.5 * 2 = 1; due after the 20-insert warm-up: 200 - 20 + 1 = 181
  assert exp.counter.get("inserts") == 200 and exp.counter.get("learner_steps") == 181
  assert json.load(open(tmp_path / "eval_report.json"))["env_steps"] == 400
  # eval.csv: the critic's view at the evaluation episodes' start states beside Monte-Carlo; with the neutral
  # measure the risk is the mean, on both sides.
  import csv
  rows = list(csv.DictReader(open(tmp_path / "eval.csv")))
  for r in rows:
    assert float(r["critic_risk_at_start"]) == pytest.approx(float(r["critic_mean_at_start"]), rel=1e-5)
    assert float(r["critic_pooled_risk_at_start"]) == pytest.approx(float(r["critic_mean_at_start"]), rel=1e-5)
    assert float(r["monte_carlo_risk_at_start"]) == pytest.approx(float(r["monte_carlo_mean_at_start"]), rel=1e-5)
    # cartpole_balance rewards lie in [0, 1] per frame, so a discounted return of 50 agent steps of 2 frames lies in
    # [0, 2 * (1 - 0.99**50) / 0.01] = [0, 79.0]
    assert 0.0 <= float(r["monte_carlo_mean_at_start"]) <= 79.0
    # The rest past the 1 s limit, from the critic, weighted by 0.99^50 = 0.605: the bootstrapped return differs
    # from the truncated one (the critic's value at the last state is not 0 at initialisation) and is the same
    # kind of number (risk = mean with the neutral measure).
    assert float(r["monte_carlo_bootstrapped_mean_at_start"]) != float(r["monte_carlo_mean_at_start"])
    assert float(r["monte_carlo_bootstrapped_risk_at_start"]) == pytest.approx(
        float(r["monte_carlo_bootstrapped_mean_at_start"]), rel=1e-5)


def test_the_recipe_holds_no_action_and_inserts_one_transition_per_frame(tmp_path):
  # The recipe's action repeat is 1 since the ablation (benchmarks/results/ablations/); the paper's too.
  assert experiment_config.PRESETS["control"] == {"action_repeat": 1, "updates_per_frame": 1.0}
  assert ExperimentConfig(task="cartpole_balance").action_repeat == 1
  # cartpole_balance for 1 s = 100 frames = 100 agent steps per episode; 200 frames -> 200 inserts, and at 1 update
  # per frame after the 20-insert warm-up 200 - 20 + 1 = 181 updates.
  exp = _tiny_experiment(tmp_path, num_steps=200, eval_every=200)
  exp.run()
  assert exp.counter.get("train_steps") == 200 and exp.counter.get("inserts") == 200
  assert exp.counter.get("learner_steps") == 181


def test_old_run_folders_are_read_with_action_repeat_1_and_refused_otherwise():
  old = {"experiment": {"task": "walker_walk", "num_steps": 1000, "updates_per_step": 0.125, "action_repeat": 1},
         "agent": "sdpg", "agent_config": {"batch_size": 256}, "risk": "neutral"}
  new = experiment_config.upgrade_run_description(old)
  assert new["format"] == experiment_config.RUN_FORMAT
  assert new["experiment"]["updates_per_frame"] == 0.125 and "updates_per_step" not in new["experiment"]
  assert new["agent_config"]["pre_tanh_penalty"] == 0.0  # what the old run trained with
  # SDPG fields added within format 2 take the values the code before them ran with.
  assert new["agent_config"]["action_layer"] == 2 and new["agent_config"]["target_policy_noise"] == 0.0
  assert new["agent_config"]["num_critics"] == 1
  saved = {**new, "agent_config": {"target_policy_noise": 0.2}}
  assert experiment_config.upgrade_run_description(saved)["agent_config"]["target_policy_noise"] == 0.2
  old["experiment"]["action_repeat"] = 2
  with pytest.raises(experiment_config.RunFormatError, match="agent steps at action_repeat=2"):
    experiment_config.upgrade_run_description(old, "runs/x/config.json")


def test_recipe_init_makes_the_sdpg_critic_push_depend_more_on_the_state():
  # The share of states whose initial dE[z]/da has the majority sign, per action component (0.5: none in common).
  # Measured on walker_walk (benchmarks/critic_init_push.py); here on fixed random states of a 12-dim task.
  spec = agent_testing.fake_spec(obs_dim=12, act_dim=4)
  states = jnp.asarray(np.random.default_rng(0).normal(size=(500, 12)).astype(np.float32))
  q = jax.random.normal(jax.random.PRNGKey(7), (1, 51, 1))
  recipe = agents.PRESETS["sdpg"]["control"]
  settings = {  # the authors' layout (the action at layer 2, one generator) with their init and with ours; the recipe
      "add": SDPGConfig(**{**recipe.__dict__, "noise_mode": "add", "action_layer": 2, "num_critics": 1}),
      "concat": SDPGConfig(**{**recipe.__dict__, "noise_mode": "concat", "action_layer": 2, "num_critics": 1}),
      "recipe": recipe}
  agreement = {}
  for name, config in settings.items():
    nets = sdpg_networks(spec, config)
    mean_z = lambda p, o, a: jnp.mean(nets.critic_apply(p, o[None], a[None], q))
    grad = jax.vmap(jax.grad(mean_z, argnums=2), in_axes=(None, 0, None))
    values = []
    for seed in range(3):
      g = np.asarray(grad(nets.critic_init(jax.random.PRNGKey(seed)), states, jnp.zeros(4)))
      positive = np.mean(g > 0, axis=0)
      values.append(np.mean(np.maximum(positive, 1 - positive)))
    agreement[name] = float(np.mean(values))
  assert agreement["concat"] < agreement["add"] - 0.03, agreement
  assert agreement["recipe"] < agreement["concat"] - 0.03, agreement  # the action at layer 1 (with the observation)


class _Poisoned:
  """Wraps a learner: from update ``at`` on, its critic loss is NaN (an injected divergence)."""

  def __init__(self, learner, at):
    self._learner, self._at, self._steps = learner, at, 0

  def __getattr__(self, name):
    return getattr(self._learner, name)

  def step(self):
    self._steps += 1
    metrics = dict(self._learner.step())
    if self._steps >= self._at:
      metrics["critic_loss"] = jnp.float32(np.nan)
    return metrics

  def step_many(self, num_updates):
    from sdpg_control import core
    return core.Learner.step_many(self, num_updates)  # one poisoned step() per update


def test_a_diverging_run_stops_with_the_update_and_keeps_the_last_good_checkpoint(tmp_path):
  exp = _tiny_experiment(tmp_path, action_repeat=1, updates_per_frame=1.0, num_steps=1000)
  # 20-insert warm-up, 1 update per frame: update 200 happens at frame 219, after the checkpoint at frame 200.
  exp.learning_actor._learner = _Poisoned(exp.learner, at=200)
  with pytest.raises(DivergenceError) as info:
    exp.run()
  message = str(info.value)
  assert "learner update 200" in message and "critic_loss = nan" in message and "Hint" in message
  latest = exp.checkpointer.latest()
  assert latest.endswith("ckpt_0000000200.npz") and latest in message
  checkpointing.load(latest)  # intact
  assert not os.path.exists(tmp_path / "eval_report.json")  # no final report from a diverged run


def test_gradient_cosine_by_hand():
  from sdpg_control import diagnostics
  # rows: (1, 0) vs (1, 0): 1; (1, 0) vs (0, 2): 0; (1, 1) vs (-1, -1): -1 -> mean 0
  g_risk = jnp.array([[1.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
  g_mean = jnp.array([[1.0, 0.0], [0.0, 2.0], [-1.0, -1.0]])
  assert float(diagnostics.gradient_cosine(g_risk, g_mean)) == pytest.approx(0.0, abs=1e-6)
  assert float(diagnostics.gradient_cosine(g_risk[:1], g_mean[:1])) == pytest.approx(1.0)


def test_actor_diagnostics_by_hand():
  from sdpg_control import diagnostics
  g_risk = jnp.array([[1.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
  g_mean = jnp.array([[1.0, 0.0], [0.0, 2.0], [-1.0, -1.0]])
  # |u| sorted = 0, 1, ..., 5; linear interpolation at position q (6 - 1): p50 at 2.5 -> 2 + 0.5 (3 - 2) = 2.5,
  # p99 at 0.99 * 5 = 4.95 -> 4 + 0.95 (5 - 4) = 4.95
  u = jnp.array([[0.0, -1.0], [2.0, -3.0], [4.0, -5.0]])
  d = diagnostics.actor_diagnostics(g_risk, g_mean, u)
  assert sorted(d) == ["pre_tanh_p50", "pre_tanh_p99", "risk_mean_grad_cosine"]
  assert float(d["risk_mean_grad_cosine"]) == pytest.approx(0.0, abs=1e-6)  # as test_gradient_cosine_by_hand
  assert float(d["pre_tanh_p50"]) == pytest.approx(2.5)
  assert float(d["pre_tanh_p99"]) == pytest.approx(4.95)


@pytest.mark.parametrize("agent", ["sdpg", "d4pg"])
def test_learner_diagnostics_cosine_is_one_for_neutral_and_logged(agent, tmp_path):
  spec = agent_testing.fake_spec()
  config = SDPG_TINY if agent == "sdpg" else D4PG_TINY
  builder = agents.make_builder(agent, config)
  cosines = {}
  for spec_text in ("neutral", "cvar0.1"):
    learner = builder.make_learner(spec, risk.parse(spec_text), 0, agent_testing.batch_sampler(spec, 8))
    assert learner.diagnose() == {}  # no update yet
    for _ in range(3):
      learner.step()
    cosines[spec_text] = float(learner.diagnose()["risk_mean_grad_cosine"])
  assert cosines["neutral"] == pytest.approx(1.0, abs=1e-4)  # the mean's gradient against itself
  assert -1.0 <= cosines["cvar0.1"] <= 1.0
  exp = _tiny_experiment(tmp_path, action_repeat=1, updates_per_frame=1.0, num_steps=200)
  exp.run()
  header = (tmp_path / "learner.csv").read_text().splitlines()[0].split(",")
  assert {"risk_mean_grad_cosine", "actions_at_bound", "pre_tanh_p50", "pre_tanh_p99"} <= set(header)
