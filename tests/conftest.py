# gaitshift chooses MUJOCO_GL before mujoco is first imported; import it before any test module
# imports mujoco, or mujoco falls back to GLFW (which needs a display).
import gaitshift  # noqa: F401
