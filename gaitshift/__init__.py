"""gaitshift: spontaneous gait transitions under CPG control, reduced and embodied."""
import os as _os

from .output.egl import default_gl_backend as _default_gl_backend

# MuJoCo reads MUJOCO_GL when it is first imported. Off-screen EGL is the default for a headless
# simulator where libEGL loads; elsewhere "disable" keeps physics working (MUJOCO_GL=egl without
# libEGL breaks `import mujoco` itself) and rendering says which packages to install. A user's own
# choice (osmesa, glfw) is respected.
_os.environ.setdefault("MUJOCO_GL", _default_gl_backend())

__version__ = "0.1.0"
