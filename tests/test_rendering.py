"""Offscreen rendering on a headless machine: a few frames of a task to a GIF, where a renderer works."""
import os
import subprocess
import sys

import numpy as np
import pytest

from sdpg_control import rendering

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_RENDER = """
import sys
from sdpg_control import envs, rendering
env = envs.make_environment("cartpole_swingup", seed=0)
env.reset()
frames = [env.physics.render(height=48, width=64, camera_id=0)]
for _ in range(3):
    env.step([0.5])
    frames.append(env.physics.render(height=48, width=64, camera_id=0))
rendering.write_gif(frames, sys.argv[1])
"""

BACKEND = rendering.choose_backend()


@pytest.mark.skipif(BACKEND is None, reason="no offscreen renderer works here (EGL or OSMesa); install one with: "
                    + rendering.INSTALL_HINT)
def test_a_task_renders_to_a_gif(tmp_path):
  from PIL import Image
  path = tmp_path / "clip.gif"
  env = {**os.environ, "MUJOCO_GL": BACKEND, "PYOPENGL_PLATFORM": BACKEND}
  result = subprocess.run([sys.executable, "-c", _RENDER, str(path)], env=env, cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
  assert result.returncode == 0, result.stderr[-2000:]
  with Image.open(path) as gif:
    assert gif.n_frames == 4 and gif.size == (64, 48)
    assert np.asarray(gif.convert("RGB")).std() > 0  # a picture, not a blank frame


def test_an_unusable_backend_is_reported_as_not_working():
  assert not rendering.works("no-such-backend")
