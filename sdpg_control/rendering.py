"""Choosing an offscreen OpenGL backend for MuJoCo on a headless machine (for videos; training needs none).

MuJoCo reads ``MUJOCO_GL`` once, when dm_control's renderer is first imported, so the choice is made before that:
:func:`choose_backend` tries each candidate in a short subprocess that renders one frame of a tiny model, and
returns the first that works. EGL comes first (Mesa's EGL renders on the CPU when there is no GPU; with a GPU driver
it uses the GPU), then OSMesa (CPU only). With a display, GLFW is tried first.
"""
import os
import subprocess
import sys
from typing import Optional

INSTALL_HINT = "apt-get install -y libosmesa6   (or libegl1 libegl-mesa0; scripts/setup.sh does this as root)"

_PROBE = """
import mujoco
model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
renderer = mujoco.Renderer(model, 8, 8)
renderer.update_scene(mujoco.MjData(model))
assert renderer.render().shape == (8, 8, 3)
"""


def works(backend: str, timeout: float = 60.0) -> bool:
  """Whether MuJoCo can render offscreen with ``MUJOCO_GL=backend`` on this machine (a subprocess tries it)."""
  env = {**os.environ, "MUJOCO_GL": backend}
  env.pop("PYOPENGL_PLATFORM", None)
  if backend != "glfw":
    env["PYOPENGL_PLATFORM"] = backend
  try:
    result = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=timeout)
  except (OSError, subprocess.TimeoutExpired):
    return False
  return result.returncode == 0


def choose_backend() -> Optional[str]:
  """The first working backend among glfw (only with a DISPLAY), egl and osmesa; None when none works."""
  candidates = (["glfw"] if os.environ.get("DISPLAY") else []) + ["egl", "osmesa"]
  for backend in candidates:
    if works(backend):
      return backend
  return None


def select_backend(user_choice: Optional[str]) -> Optional[str]:
  """Sets ``MUJOCO_GL`` (and ``PYOPENGL_PLATFORM``) for this process before MuJoCo renders: the user's own choice
  when they set one (``user_choice``, read before this package set its headless default), else
  :func:`choose_backend`'s. Returns the backend, or None when no renderer works (MUJOCO_GL is then left as is)."""
  backend = user_choice if user_choice and user_choice.lower() not in ("disable", "off") else None
  if backend is None and not user_choice:
    backend = choose_backend()
  if backend is not None:
    os.environ["MUJOCO_GL"] = backend
    if backend in ("egl", "osmesa"):
      os.environ.setdefault("PYOPENGL_PLATFORM", backend)
  return backend


def write_gif(frames, path: str, duration_ms: int = 40) -> None:
  """frames [T] of uint8 [H, W, 3] -> an animated GIF at ``path`` (written atomically)."""
  from PIL import Image
  images = [Image.fromarray(f) for f in frames]
  tmp = path + ".tmp.gif"
  images[0].save(tmp, save_all=True, append_images=images[1:], duration=duration_ms, loop=0)
  os.replace(tmp, path)
