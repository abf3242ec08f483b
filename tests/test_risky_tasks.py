"""Risky task variants and perturbations: the documented rules, their rates, seeding and event counts."""
import numpy as np
import pytest

from sdpg_control import envs, environment_loop
from sdpg_control.envs import perturbations, risky, state
from sdpg_control.testing import fakes


def _hold(env, physics_setter, steps):
  """Steps ``env`` with zero actions, calling ``physics_setter(physics)`` before every step; returns the rewards."""
  rewards = []
  for _ in range(steps):
    physics_setter(env.physics)
    rewards.append(float(env.step(np.zeros(env.action_spec().shape, np.float32)).reward))
  return np.array(rewards)


def _binomial_tolerance(n, p, z=4.0):
  """A 4-sigma band on the count of a Binomial(n, p): a fixed-seed test that still fails on a wrong rate."""
  return z * np.sqrt(n * p * (1 - p))


def test_point_mass_penalty_fires_at_the_documented_rate_inside_the_band_only():
  env = envs.make_environment("point_mass_risky", seed=0, time_limit=100.0)  # 5000 control steps
  task = env.task
  env.reset()

  def inside(physics):  # pin the mass at the band's centre, at rest
    physics.named.data.qpos[["root_x", "root_y"]] = (0.0, 0.0)
    physics.named.data.qvel[:] = 0.0

  rewards = _hold(env, inside, 4000)
  hits = int(np.sum(rewards == task.penalty))
  # p = 0.005 over 4000 steps: 20 expected, sd sqrt(4000 * 0.005 * 0.995) = 4.46, so 20 +- 17.8 (0.03 would give 120).
  assert task.prob == 0.005 and task.penalty == -60.0
  assert abs(hits - 20) <= _binomial_tolerance(4000, 0.005)
  assert envs.episode_risk_events(env) == hits
  # Without a penalty, the reward at x = 0 is (0 + 0.25) / 0.5 = 0.5.
  np.testing.assert_allclose(rewards[rewards != task.penalty], 0.5, atol=1e-6)

  env.reset()
  def outside(physics):  # in the gap above the band (|y| > 0.24), still at x = 0
    physics.named.data.qpos[["root_x", "root_y"]] = (0.0, 0.27)
    physics.named.data.qvel[:] = 0.0
  rewards = _hold(env, outside, 2000)
  assert envs.episode_risk_events(env) == 0 and np.all(rewards >= 0.0)


def test_point_mass_start_target_and_reward_shape():
  env = envs.make_environment("point_mass_risky", seed=3)
  timestep = env.reset()
  x, y = timestep.observation[:2]
  assert -0.27 <= x <= -0.23 and -0.02 <= y <= 0.02           # start (-0.25, 0) +- 0.02
  np.testing.assert_allclose(timestep.observation[2:], 0.0)   # at rest
  # r = clip((x + 0.25) / 0.5, 0, 1): 0.25 at x = -0.125, 1 at the right wall (x = 0.29 is past 0.25).
  task = env.task
  for x, expected in [(-0.125, 0.25), (0.29, 1.0), (-0.29, 0.0)]:
    env.physics.named.data.qpos[["root_x", "root_y"]] = (x, 0.27)
    env.physics.forward()
    assert task.get_reward(env.physics) == pytest.approx(expected, abs=1e-6)
  # 10 s of 0.02 s control steps.
  steps = 0
  while not timestep.last():
    timestep = env.step(np.zeros(2, np.float32))
    steps += 1
  assert steps == 500


# The rules the README's task table states (v_max m/s, p, penalty).
RULES = {"cheetah_run_risky": (3.0, 0.004, -40.0), "walker_run_risky": (2.0, 0.05, -5.0)}


@pytest.mark.parametrize("task, speed_of, set_speed", [
    ("cheetah_run_risky", lambda p: p.speed(), lambda p, v: p.named.data.qvel.__setitem__("rootx", v)),
    ("walker_run_risky", lambda p: p.horizontal_velocity(),
     lambda p, v: p.named.data.qvel.__setitem__("rootx", v)),
])
def test_locomotion_penalty_above_speed_threshold_only(task, speed_of, set_speed):
  env = envs.make_environment(task, seed=0)
  inner = env.task
  env.reset()
  # dm_control computes the reward after the physics step; the speed rule reads physics.speed() then. Drive the
  # speed by setting the root's velocity before each step (it decays little over one control step).
  fast = []
  for _ in range(3000):
    set_speed(env.physics, 6.0)
    timestep = env.step(np.zeros(env.action_spec().shape, np.float32))
    fast.append((float(timestep.reward), inner.risk_event, speed_of(env.physics) > inner.v_max))
    if timestep.last():
      env.reset()
  risky_steps = [f for f in fast if f[2]]
  hits = sum(f[1] for f in risky_steps)
  n = len(risky_steps)
  assert n > 2500  # the speed stayed above v_max (3 m/s for the cheetah, 2 for the walker) almost always
  # The walker's p = 0.05: n * 0.05 expected (about 140 of 2900), 4 sigma about 47. The cheetah's p = 0.004: about
  # 12 of 2900, 4 sigma about 14 (the old rule's 0.05 would give about 145, far outside).
  assert (inner.v_max, inner.prob, inner.penalty) == RULES[task]
  assert abs(hits - inner.prob * n) <= _binomial_tolerance(n, inner.prob)
  assert all(r == inner.penalty for r, hit, _ in fast if hit)
  assert not any(hit for _, hit, is_risky in fast if not is_risky)

  env.reset()
  for _ in range(500):  # standing still: never above v_max
    timestep = env.step(np.zeros(env.action_spec().shape, np.float32))
    assert not inner.risk_event or speed_of(env.physics) > inner.v_max


def test_risky_tasks_same_seed_same_penalties():
  def penalties(seed):
    env = envs.make_environment("point_mass_risky", seed=seed)
    env.reset()
    def inside(physics):
      physics.named.data.qpos[["root_x", "root_y"]] = (0.0, 0.0)
    return _hold(env, inside, 400)
  np.testing.assert_array_equal(penalties(1), penalties(1))
  assert not np.array_equal(penalties(1), penalties(2))


def _rollout(task, seed, steps=150, action=0.3):
  env = envs.make_environment(task, seed=seed)
  timestep = env.reset()
  obs = [timestep.observation]
  for _ in range(steps):
    timestep = env.step(np.full(env.action_spec().shape, action, np.float32))
    obs.append(timestep.observation)
  return np.stack(obs), env


@pytest.mark.parametrize("modifier", ["+push:rate=5", "+action_noise:sigma=0.3"])
def test_perturbations_change_the_trajectory_and_respect_seeding(modifier):
  plain, _ = _rollout("walker_walk", 0)
  perturbed, env = _rollout("walker_walk" + modifier, 0)
  again, _ = _rollout("walker_walk" + modifier, 0)
  other, _ = _rollout("walker_walk" + modifier, 1)
  # The task's own start state depends on the seed, so compare seed 1 with the unperturbed seed-1 run too.
  plain_other, _ = _rollout("walker_walk", 1)
  assert not np.allclose(plain, perturbed)
  np.testing.assert_array_equal(perturbed, again)
  assert not np.allclose(other - plain_other, perturbed - plain)


def test_push_counts_pushes_at_the_documented_rate_and_clears_the_force():
  env = envs.make_environment("cheetah_run+push:rate=2:force=100:duration=0.05", seed=0)
  push = [s for s in envs.events.event_sources(env) if isinstance(s, perturbations.PushPerturbation)][0]
  assert push.force == 100.0 and push.push_steps == 5     # 0.05 s / 0.01 s
  assert push.start_prob == pytest.approx(0.02)           # 2 per second * 0.01 s
  env.reset()
  starts, free_steps, applied = 0, 0, []
  for _ in range(1000):
    free = push._remaining == 0
    env.step(np.zeros(6, np.float32))
    free_steps += free
    starts += push.risk_event
    applied.append(np.linalg.norm(env.physics.data.xfrc_applied[1, :3]))
  assert starts == envs.episode_risk_events(env)
  # A push can only start on a free step: starts ~ Binomial(free_steps, 0.02).
  assert abs(starts - 0.02 * free_steps) <= _binomial_tolerance(free_steps, 0.02)
  assert set(np.round(applied, 6)) <= {0.0, 100.0}
  env.reset()
  assert np.all(env.physics.data.xfrc_applied == 0.0) and envs.episode_risk_events(env) == 0


def test_push_default_force_is_the_robot_weight():
  env = envs.make_environment("walker_walk+push", seed=0)
  push = envs.events.event_sources(env)[0]
  # walker: the subtree of its torso (body 1) is the whole robot, 28.54 kg; weight = 28.54 * 9.81 = 280 N.
  assert push.force == pytest.approx(env.physics.model.body_subtreemass[1] * 9.81)
  assert push.force == pytest.approx(280.0, abs=1.0)


def test_action_noise_is_clipped_gaussian_in_canonical_units():
  class Recorder(fakes.FakeEnvironment):
    def __init__(self):
      super().__init__(act_dim=2, episode_length=100_000)
      self.actions = []
    def step(self, action):
      self.actions.append(np.array(action))
      return super().step(action)
  inner = Recorder()
  env = perturbations.ActionNoise(inner, seed=0, sigma=0.2)
  env.reset()
  for _ in range(20_000):
    env.step(np.array([0.0, 0.95], np.float32))
  actions = np.stack(inner.actions)
  # Around 0: N(0, 0.2^2), so the std is 0.2 (+- 0.005 at 20k draws). Near the bound 1: clipped, never above 1.
  assert abs(actions[:, 0].std() - 0.2) < 0.005 and abs(actions[:, 0].mean()) < 0.005
  assert actions[:, 1].max() <= 1.0 and np.mean(actions[:, 1] == 1.0) > 0.3  # P(0.95 + 0.2 eps > 1) = 0.40


@pytest.mark.parametrize("bad, message", [
    ("walker_walk+psh", "unknown modifier '+psh'"),
    ("walker_walk+push:forse=3", "takes force=<number>"),
    ("walker_walk+push:force=abc", "must be a number, got 'abc'"),
    ("walker_walk+push:rate=1000", "must lie in [0, 1]"),
    ("walker_walk+action_noise:sigma=-1", "sigma must be a finite number >= 0"),
    ("walker_wlak+push", "walker_walk"),
])
def test_bad_task_names_and_modifiers_are_named(bad, message):
  with pytest.raises(envs.UnknownTaskError) as info:
    envs.make_environment(bad)
  assert message in str(info.value)


def test_environment_state_restores_wrapper_and_task_random_states():
  def episode(env):
    timestep, obs = env.reset(), []
    for _ in range(100):
      timestep = env.step(np.full(6, 0.2, np.float32))
      obs.append(timestep.observation)
    return np.stack(obs), envs.episode_risk_events(env)
  env = envs.make_environment("cheetah_run_risky+push:rate=20+action_noise", seed=4)
  episode(env)
  saved = state.get_random_state(env)
  assert set(saved) == {"task", "wrappers"} and len(saved["wrappers"]) == 2
  first = episode(env)
  fresh = envs.make_environment("cheetah_run_risky+push:rate=20+action_noise", seed=4)
  state.set_random_state(fresh, saved)
  second = episode(fresh)
  np.testing.assert_array_equal(first[0], second[0])
  assert first[1] == second[1]
  with pytest.raises(ValueError, match="wrapper random states"):
    state.set_random_state(envs.make_environment("cheetah_run_risky", seed=4), saved)


def test_loop_reports_risk_events_for_risky_tasks_only():
  class ZeroActor:
    def observe_first(self, timestep): pass
    def observe(self, action, timestep): pass
    def update(self): pass
    def __init__(self, dim): self.dim = dim
    def select_action(self, observation): return np.zeros(self.dim, np.float32)
  env = envs.make_environment("walker_walk+push:rate=10", seed=0, time_limit=2.0)
  result = environment_loop.EnvironmentLoop(env, ZeroActor(6), should_update=False).run_episode()
  assert result["risk_events"] == envs.episode_risk_events(env) and result["risk_events"] > 0
  plain = environment_loop.EnvironmentLoop(envs.make_environment("walker_walk", seed=0, time_limit=1.0), ZeroActor(6),
                                           should_update=False).run_episode()
  assert "risk_events" not in plain


def test_risky_tasks_are_in_the_registry_with_descriptions():
  for name in risky.RISKY_TASKS:
    assert name in envs.all_tasks() and envs.get_task(name).description


def test_speed_penalty_model_by_hand(tmp_path):
  import json
  import os
  import subprocess
  import sys
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  out = tmp_path / "model.json"
  result = subprocess.run([sys.executable, os.path.join(root, "benchmarks", "speed_penalty_model.py"),
                           "--rules=3:1:-5,3..5:1:-5", "--speeds=3,4,5,12", "--episodes=2", "--steps=4",
                           "--discount=0.5", "--measures=cvar0.1,wang-0.75", f"--out={out}"],
                          capture_output=True, text=True, timeout=300, env={**os.environ, "JAX_PLATFORMS": "cpu"})
  assert result.returncode == 0, result.stderr[-2000:]
  rows = {(row["rule"], row["v"]): row for row in json.loads(out.read_text())["rows"]}
  step = {v: rows[("3:1:-5", v)] for v in (3.0, 4.0, 12.0)}
  # At v_max itself nothing is penalised: 4 steps of 3 / 10 = 1.2; discounted 0.3 (1 + .5 + .25 + .125) = 0.5625.
  assert step[3.0]["return_mean"] == pytest.approx(1.2) and step[3.0]["return_cvar_0.1"] == pytest.approx(1.2)
  assert step[3.0]["discounted_mean"] == pytest.approx(0.5625) and step[3.0]["penalties_per_episode"] == 0
  # Above it with p = 1 every step is the penalty: 4 * -5 = -20; discounted -5 * 1.875 = -9.375.
  assert step[4.0]["return_mean"] == pytest.approx(-20.0) and step[4.0]["discounted_cvar_0.1"] == pytest.approx(-9.375)
  assert step[4.0]["penalties_per_episode"] == 4
  assert step[12.0]["return_mean"] == pytest.approx(-20.0)  # the capped reward 1 is replaced just the same
  # Every return is the same number, so every measure is that number: Wang's column equals the mean.
  assert step[4.0]["discounted_wang_-0.75"] == pytest.approx(-9.375)
  # The graded rule 3..5: probability 0 at 3 m/s, 1 ((5 - 3) / 2)^2 = 1 from 5 m/s on.
  graded = {v: rows[("3..5:1:-5", v)] for v in (3.0, 5.0)}
  assert graded[3.0]["return_mean"] == pytest.approx(1.2) and graded[3.0]["penalties_per_episode"] == 0
  assert graded[5.0]["return_wang_-0.75"] == pytest.approx(-20.0) and graded[5.0]["penalties_per_episode"] == 4
  assert "cvar_0.1 3, wang_-0.75 3" in result.stdout  # the best speed of each objective, after each rule


def test_point_mass_cliff_slip_probability_and_reward_by_hand():
  task = envs.make_environment("point_mass_cliff", seed=0).task
  assert (task.prob, task.penalty) == (0.015, -15.0)
  # p0 clip((x - 0.10) / 0.18, 0, 1)^2: 0 at 0.10 and below; at 0.19 (half way) 0.015 / 4 = 0.00375; 0.015 from 0.28.
  for x, expected in [(0.0, 0.0), (0.10, 0.0), (0.19, 0.00375), (0.28, 0.015), (0.29, 0.015)]:
    assert task.slip_probability(x) == pytest.approx(expected, abs=1e-12)
  env = envs.make_environment("point_mass_cliff", seed=0)
  env.reset()
  # r = clip((x + 0.25) / 0.53, 0, 1): 0.5 at x = 0.015, 1 at 0.28; below x = 0.10 no slip can happen.
  for x, expected in [(0.015, 0.5), (0.28, 1.0), (-0.29, 0.0)]:
    env.physics.named.data.qpos[["root_x", "root_y"]] = (x, 0.0)
    env.physics.forward()
    reward = env.task.get_reward(env.physics)
    assert reward == pytest.approx(expected, abs=1e-6) or (x > 0.1 and reward == -15.0)


def test_point_mass_cliff_slips_at_the_documented_rate():
  env = envs.make_environment("point_mass_cliff", seed=0, time_limit=100.0)
  env.reset()

  def at(x):
    def pin(physics):  # hold the mass at (x, 0), at rest
      physics.named.data.qpos[["root_x", "root_y"]] = (x, 0.0)
      physics.named.data.qvel[:] = 0.0
    return pin

  # At x = 0.19: p = 0.00375 over 4000 steps, 15 expected (sd 3.9); at 0.28: 0.015, 60 expected (sd 7.7).
  for x, p in [(0.19, 0.00375), (0.28, 0.015)]:
    env.reset()
    rewards = _hold(env, at(x), 4000)
    hits = int(np.sum(rewards == -15.0))
    assert envs.episode_risk_events(env) == hits
    assert abs(hits - 4000 * p) <= _binomial_tolerance(4000, p)
  env.reset()
  rewards = _hold(env, at(0.05), 2000)   # short of the hazard: never
  assert np.all(rewards >= 0.0)


def test_point_mass_cliff_scripted_trade_off():
  # benchmarks/cliff_scripted.py's claim, on fewer episodes: holding at 0.24 has the higher mean return, holding at
  # 0.15 the higher CVaR-0.1 and fewer slips (benchmarks/results/cliff_scripted.md, 100 episodes x 20 draws: 297.6 /
  # 250.4 / 2.36 against 286.2 / 262.9 / 0.35).
  import benchmark_modules  # noqa: E402  (pytest puts tests/ on sys.path)
  cliff_stats = benchmark_modules.load("cliff_stats.py", "cliff_stats")
  table = cliff_stats.rules_table([0.15, 0.24], [(0.015, -15.0)], episodes=5, discount=0.995, draws=200)
  rows = table["0.015:-15"]["rows"]
  near, far = rows["0.24"], rows["0.15"]
  assert near["return_mean"] > far["return_mean"] + 5
  assert far["return_cvar_0.1"] > near["return_cvar_0.1"] + 5
  assert far["risk_events_per_episode"] < near["risk_events_per_episode"] - 1


def test_cliff_band_rules_parse_or_default_to_the_task_rule():
  # The cliff scripts' --rules: none given is point_mass_cliff's own rule (p = 0.015, c = -15); "0.03:-30" is
  # (0.03, -30.0); a text that is not p:c, or a p outside [0, 1], raises naming the text.
  import benchmark_modules  # noqa: E402
  cliff_stats = benchmark_modules.load("cliff_stats.py", "cliff_stats")
  assert cliff_stats.band_rules([]) == [(0.015, -15.0)]
  assert cliff_stats.band_rules(["0.03:-30", "0:-5"]) == [(0.03, -30.0), (0.0, -5.0)]
  with pytest.raises(ValueError, match="'0.03'"):
    cliff_stats.band_rules(["0.03"])
  with pytest.raises(ValueError, match="'1.5:-30'"):
    cliff_stats.band_rules(["1.5:-30"])


def test_point_mass_cliff_steep_is_the_cliff_with_its_own_rule():
  env = envs.make_environment("point_mass_cliff_steep", seed=0, time_limit=100.0)
  task = env.task
  assert (task.prob, task.penalty) == (0.01, -30.0)
  # p0 ((x - 0.10) / 0.18)^2: at 0.19 0.01 / 4 = 0.0025; 0.01 from 0.28; the reward is the cliff's.
  for x, expected in [(0.10, 0.0), (0.19, 0.0025), (0.28, 0.01)]:
    assert task.slip_probability(x) == pytest.approx(expected, abs=1e-12)
  env.reset()
  env.physics.named.data.qpos[["root_x", "root_y"]] = (0.015, 0.0)
  env.physics.forward()
  assert env.task.get_reward(env.physics) == pytest.approx(0.5, abs=1e-6)
  # Held at 0.28 for 4000 steps: 40 slips expected (sd 6.3), each worth exactly -30.
  env.reset()

  def pin(physics):
    physics.named.data.qpos[["root_x", "root_y"]] = (0.28, 0.0)
    physics.named.data.qvel[:] = 0.0
  rewards = _hold(env, pin, 4000)
  hits = int(np.sum(rewards == -30.0))
  assert envs.episode_risk_events(env) == hits
  assert abs(hits - 40) <= _binomial_tolerance(4000, 0.01)
  assert np.all((rewards == -30.0) | (rewards >= 0.0))


def test_held_return_to_go_by_hand():
  import benchmark_modules  # noqa: E402
  cliff_stats = benchmark_modules.load("cliff_stats.py", "cliff_stats")
  # Held at 0.015 (reward 0.5, no slip) for 3 agent steps of 2 control steps, discount 0.5 per agent step:
  # 2 * 0.5 * (1 + 0.5 + 0.25) = 1.75, every sample.
  g = cliff_stats.held_return_to_go(0.015, 0.01, -30.0, discount=0.5, agent_steps=3, samples=50)
  np.testing.assert_allclose(g, 1.75)
  # At 0.28 with p0 = 1 every control step slips: 2 * -30 * 1.75 = -105.
  g = cliff_stats.held_return_to_go(0.28, 1.0, -30.0, discount=0.5, agent_steps=3, samples=50)
  np.testing.assert_allclose(g, -105.0)
  # At 0.19 with p0 = 1: p = 1/4 per control step, reward (0.19 + 0.25) / 0.53 = 0.8302 otherwise; one agent step
  # (discount irrelevant): 2 slips w.p. 1/16 (-60), 1 w.p. 6/16 (-29.17), none w.p. 9/16 (1.6604); mean
  # 2 * (0.75 * 0.8302 + 0.25 * -30) = -13.755.
  g = cliff_stats.held_return_to_go(0.19, 1.0, -30.0, discount=0.9, agent_steps=1, samples=200_000)
  assert g.mean() == pytest.approx(-13.755, abs=0.15)
  assert set(np.round(np.unique(g), 3)) == {-60.0, -29.17, 1.66}
  # Without action repeat (the recipe since 2026-12-22) each agent step is one control step: held at 0.015 for 3
  # steps, 0.5 * (1 + 0.5 + 0.25) = 0.875; at 0.19 with p0 = 1 one step is -30 w.p. 1/4, 0.8302 w.p. 3/4.
  g = cliff_stats.held_return_to_go(0.015, 0.01, -30.0, discount=0.5, agent_steps=3, action_repeat=1, samples=50)
  np.testing.assert_allclose(g, 0.875)
  g = cliff_stats.held_return_to_go(0.19, 1.0, -30.0, discount=0.9, agent_steps=1, action_repeat=1, samples=50_000)
  assert set(np.round(np.unique(g), 3)) == {-30.0, 0.83}
  assert g.mean() == pytest.approx(0.75 * 0.8302 - 7.5, abs=0.1)


def test_steep_cliff_separates_the_objectives_at_the_hold():
  # benchmarks/results/cliff_objective.md: under the cliff's rule the CVaR-0.1 of the held return-to-go is flat
  # (121.4-122.9 over x = 0.10-0.18); under the steep rule the tail's best hold is near the hazard's start and the
  # mean's near 0.20, each well ahead of the other's choice.
  import benchmark_modules  # noqa: E402
  cliff_stats = benchmark_modules.load("cliff_stats.py", "cliff_stats")
  table = cliff_stats.hold_objective_table([0.1, 0.12, 0.2], [(0.015, -15.0), (0.01, -30.0)], samples=5000)
  flat, steep = table["0.015:-15"], table["0.01:-30"]
  assert abs(flat["0.12"]["cvar"] - flat["0.2"]["cvar"]) < 5
  assert steep["0.12"]["cvar"] > steep["0.2"]["cvar"] + 15
  assert steep["0.2"]["mean"] > steep["0.12"]["mean"] + 8
  # Without action repeat (cliff_objective_action_repeat_1.md: 65.9 against 47.4, means 69.0 against 75.0) the
  # steep rule still separates them, on values about half as large.
  steep = cliff_stats.hold_objective_table([0.12, 0.2], [(0.01, -30.0)], samples=5000, agent_steps=500,
                                           action_repeat=1)["0.01:-30"]
  assert steep["0.12"]["cvar"] > steep["0.2"]["cvar"] + 12
  assert steep["0.2"]["mean"] > steep["0.12"]["mean"] + 4


def test_graded_cheetah_rule_fires_at_the_probability_of_each_step_speed():
  """RiskyCheetah with v_full: a step's penalty probability is p clip((v - v_max) / (v_full - v_max), 0, 1)^2 at
  the speed the step ends with; the hits over a run of driven steps match the sum of those probabilities."""
  from dm_control.rl import control
  from dm_control.suite import cheetah
  physics = cheetah.Physics.from_xml_string(*cheetah.get_model_and_assets())
  task = risky.RiskyCheetah(v_max=2.0, prob=0.2, penalty=-7.0, v_full=6.0, random=3)
  env = control.Environment(physics, task, time_limit=1000.0)
  assert risky.penalty_rule(env) == {"prob": 0.2, "penalty": -7.0, "v_max": 2.0, "v_full": 6.0}
  env.reset()
  probs, hits = [], 0
  for i in range(4000):
    env.physics.named.data.qvel["rootx"] = 2.0 + 4.0 * (i % 5) / 4  # 2, 3, 4, 5, 6 m/s in turn
    timestep = env.step(np.zeros(env.action_spec().shape, np.float32))
    v = env.physics.speed()
    probs.append(risky.speed_hit_probability(v, 2.0, 0.2, 6.0))
    hits += task.risk_event
    assert timestep.reward == -7.0 if task.risk_event else timestep.reward >= 0.0
  probs = np.array(probs)
  # Near the set speeds p is 0 (2 m/s, minus the step's small decay), 0.2 / 16, 0.2 / 4, 0.2 * 9 / 16, ~0.2: an
  # expected count about 4000 / 5 * (0 + 0.0125 + 0.05 + 0.1125 + 0.2) = 300 (the recorded p's sum, below).
  assert 250 < probs.sum() < 320
  assert abs(hits - probs.sum()) <= 4.0 * np.sqrt(np.sum(probs * (1 - probs)))
  with pytest.raises(ValueError, match="v_full = 1.5 must be above v_max = 2"):
    risky.RiskyCheetah(v_max=2.0, v_full=1.5)
