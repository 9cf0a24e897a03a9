"""gaitshift: spontaneous gait transitions under CPG control, reduced and embodied.

Importing it changes nothing (no environment variable, no GL library, no matplotlib backend): the
OpenGL backend is chosen when a renderer is created (``gaitshift.output.egl``).
"""

__version__ = "0.1.0"
