import os

import numpy as np
import pytest

from sdpg_control import envs, specs
from sdpg_control.envs import wrappers
from sdpg_control.testing import fakes


def test_every_control_suite_task_is_registered():
  # dm_control 1.0.52: 51 Control Suite tasks; with this toolkit's 6 risky variants (point_mass_risky,
  # point_mass_cliff, point_mass_cliff_steep, cheetah_run_risky, cheetah_run_graded, walker_run_risky), the 57
  # task names.
  from dm_control import suite
  assert len(suite.ALL_TASKS) == 51
  assert {f"{d}_{t}" for d, t in suite.ALL_TASKS} <= set(envs.all_tasks()) and len(envs.all_tasks()) == 57


@pytest.mark.parametrize("task", envs.all_tasks())
def test_every_task_steps_with_flat_float32_observations(task):
  # The suite runs headless (MUJOCO_GL=disable, scripts/test.sh): every task, quadruped_escape included, resets and
  # steps without a renderer.
  env = envs.make_environment(task, seed=0)
  spec = specs.make_environment_spec(env)
  assert spec.observations.dtype == np.float32 and len(spec.observations.shape) == 1
  np.testing.assert_array_equal(spec.actions.minimum, -1.0)
  np.testing.assert_array_equal(spec.actions.maximum, 1.0)
  rng = np.random.default_rng(0)
  timestep = env.reset()
  for _ in range(3):
    assert timestep.observation.dtype == np.float32
    assert timestep.observation.shape == spec.observations.shape
    assert np.all(np.isfinite(timestep.observation))
    timestep = env.step(rng.uniform(-1, 1, spec.actions.shape).astype(np.float32))
    assert np.float32(timestep.reward).dtype == np.float32


def test_unknown_task_suggests_close_matches():
  with pytest.raises(envs.UnknownTaskError) as info:
    envs.make_environment("walker_wlak")
  message = str(info.value)
  assert "'walker_wlak'" in message and "walker_walk" in message and "--list_tasks" in message


def test_same_seed_same_episode_and_different_seed_differs():
  def rollout(seed):
    env = envs.make_environment("cartpole_swingup", seed=seed)
    obs = [env.reset().observation]
    for _ in range(5):
      obs.append(env.step(np.array([0.3], np.float32)).observation)
    return np.stack(obs)
  np.testing.assert_array_equal(rollout(3), rollout(3))
  assert not np.allclose(rollout(3), rollout(4))


class _RecordingEnv(fakes.FakeEnvironment):
  def __init__(self, low, high, **kw):
    super().__init__(**kw)
    self._low, self._high = np.asarray(low, np.float32), np.asarray(high, np.float32)
    self.actions = []

  def action_spec(self):
    from dm_env import specs as s
    return s.BoundedArray((2,), np.float32, self._low, self._high)

  def step(self, action):
    self.actions.append(np.array(action))
    return super().step(action)


def test_canonical_actions_map_to_bounds_and_clip():
  inner = _RecordingEnv(low=[0.0, -2.0], high=[10.0, 2.0], act_dim=2)
  env = wrappers.CanonicalAction(inner)
  env.reset()
  env.step(np.array([-1.0, 1.0]))
  env.step(np.array([0.0, 0.5]))
  env.step(np.array([3.0, -7.0]))  # outside [-1, 1]: clipped, documented behaviour
  # -1 -> low, +1 -> high; 0 -> midpoint (5, 0); 0.5 on [-2, 2] -> 1.
  np.testing.assert_allclose(inner.actions[0], [0.0, 2.0])
  np.testing.assert_allclose(inner.actions[1], [5.0, 1.0])
  np.testing.assert_allclose(inner.actions[2], [10.0, -2.0])
  with pytest.raises(ValueError, match="finite"):
    env.step(np.array([np.nan, 0.0]))
  with pytest.raises(ValueError, match="shape"):
    env.step(np.array([0.0, 0.0, 0.0]))


def test_action_repeat_sums_rewards_and_stops_at_episode_end():
  env = wrappers.ActionRepeat(fakes.FakeEnvironment(rewards=[1, 2, 3, 4, 5], episode_length=5), 2)
  env.reset()
  assert env.step(np.zeros(2)).reward == pytest.approx(3.0)   # 1 + 2
  assert env.step(np.zeros(2)).reward == pytest.approx(7.0)   # 3 + 4
  last = env.step(np.zeros(2))                                # 5, then the episode ends
  assert last.last() and last.reward == pytest.approx(5.0)


def test_action_repeat_of_walker_halves_episode_length():
  env = envs.make_environment("walker_walk", seed=0, action_repeat=4, time_limit=1.0)  # 40 control steps
  timestep, steps = env.reset(), 0
  while not timestep.last():
    timestep = env.step(np.zeros(6, np.float32))
    steps += 1
  assert steps == 10


_ESCAPE_ROLLOUT = """
import sys
import numpy as np
if sys.argv[1] == "ours":
    from sdpg_control import envs
    env = envs.make_environment("quadruped_escape", seed=3)
    step = lambda a: env.step(a)
else:  # dm_control's own task, which needs a rendering context at reset
    from dm_control import suite
    from sdpg_control.envs import wrappers
    env = wrappers.CanonicalAction(wrappers.FlattenObservation(suite.load("quadruped", "escape", task_kwargs={"random": 3})))
    step = lambda a: env.step(a)
rng = np.random.default_rng(0)
t = env.reset()
values = [t.observation]
for _ in range(20):
    t = step(rng.uniform(-1, 1, 12))
    values.append(np.append(np.asarray(t.observation, np.float64), t.reward))
print(repr(np.concatenate(values).tolist()))
"""


def _escape_rollout(which, gl):
  import subprocess
  import sys
  env = {**os.environ, "MUJOCO_GL": gl}
  env.pop("PYOPENGL_PLATFORM", None)
  result = subprocess.run([sys.executable, "-c", _ESCAPE_ROLLOUT, which], env=env, capture_output=True, text=True,
                          timeout=300, cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
  return result


def test_headless_quadruped_escape_has_dm_controls_physics():
  theirs = _escape_rollout("dm_control", "egl")
  if theirs.returncode != 0:
    pytest.skip(f"no EGL renderer to run dm_control's own quadruped_escape: {theirs.stderr.strip()[-300:]}")
  ours = _escape_rollout("ours", "disable")
  assert ours.returncode == 0, ours.stderr[-2000:]
  np.testing.assert_allclose(eval(ours.stdout), eval(theirs.stdout), rtol=1e-6, atol=1e-6)
