"""Core library of the risk-aware controller toolkit: environments, replay, loops, loggers, checkpoints."""
import os as _os

# Headless by default: no process of this toolkit needs a display. Rendering (evaluation videos) opts in with
# MUJOCO_GL=egl or osmesa; "disable" keeps mujoco from probing for an OpenGL context at import time.
_os.environ.setdefault("MUJOCO_GL", "disable")
