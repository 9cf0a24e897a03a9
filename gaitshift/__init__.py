"""gaitshift: spontaneous gait transitions under CPG control, reduced and embodied."""
import os as _os

# MuJoCo reads MUJOCO_GL when it is first imported; off-screen EGL is the default for a headless
# simulator, but a user's own choice (osmesa, glfw) is respected.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
