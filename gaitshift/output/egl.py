"""Which OpenGL backend MuJoCo renders with, chosen when a renderer is created, and one-line errors
when none works.

MuJoCo picks its GL context class once, when ``mujoco`` is first imported, from ``MUJOCO_GL``; with
it unset it picks GLFW, which needs a display. gaitshift changes nothing at import: it decides in
:func:`check_backend`, called just before a renderer's context is made:

* ``MUJOCO_GL`` set by the user before mujoco was imported (egl, osmesa, glfw): respected.
* unset: EGL where libEGL loads. MuJoCo's renderer takes its context class from
  ``mujoco.rendering.classic.gl_context.GLContext`` when it is created, so that attribute is pointed
  at ``mujoco.egl.GLContext`` (which sets ``PYOPENGL_PLATFORM=egl`` itself); physics never needed a
  backend. Without libEGL the error names the packages to install, or ``MUJOCO_GL=osmesa``.
* A second failed attempt to create a GL context can abort the whole process, so after one failure
  :func:`note_context_failure` makes every later :func:`check_backend` raise at once.

Forking a process after an EGL context exists hangs the child: start render workers with the
``spawn`` or ``forkserver`` multiprocessing start method.
"""
from __future__ import annotations

import ctypes
import os
import sys

from gaitshift.errors import GaitshiftError

#: Debian/Ubuntu packages that provide headless EGL rendering through Mesa (llvmpipe on CPU) or
#: glvnd (the NVIDIA driver ships its own EGL vendor library).
EGL_PACKAGES = ("libegl1", "libegl-mesa0", "libgl1-mesa-dri", "libopengl0")

_DISABLED = ("disable", "disabled", "off", "false", "0")
# Shared objects that each backend dlopens; a backend whose library does not load cannot work.
# (PyOpenGL's EGL platform takes GL from libOpenGL.so.0, falling back to libGL.so.1.)
_BACKEND_LIBS = {
    "egl": ("libEGL.so.1", "libOpenGL.so.0 or libGL.so.1"),
    "osmesa": ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"),
}

_context_failure: str | None = None


def install_hint() -> str:
    """The fix for a machine without a working off-screen backend, as one sentence."""
    return (
        f"install EGL (Debian/Ubuntu: sudo apt-get install -y {' '.join(EGL_PACKAGES)}; "
        "or run .ci/apt-egl.sh), or render in software with MUJOCO_GL=osmesa "
        "(apt-get install libosmesa6)"
    )


def _loads(names: tuple[str, ...], *, all_of: bool) -> bool:
    results = []
    for name in names:
        try:
            ctypes.CDLL(name)
            results.append(True)
        except OSError:
            results.append(False)
    return all(results) if all_of else any(results)


def backend_available(backend: str) -> bool:
    """Whether the shared libraries ``backend`` needs load in this process (no context is made)."""
    backend = backend.lower().strip()
    if backend == "egl":
        return _loads(("libEGL.so.1",), all_of=True) and _loads(
            ("libOpenGL.so.0", "libGL.so.1"), all_of=False)
    if backend == "osmesa":
        return _loads(_BACKEND_LIBS["osmesa"], all_of=False)
    return backend not in _DISABLED


def default_gl_backend() -> str:
    """The backend used when the user sets none: ``"egl"`` where libEGL loads, else ``"disable"``."""
    return "egl" if backend_available("egl") else "disable"


def _use_egl_context() -> None:
    """Point MuJoCo's renderer at the EGL context class (mujoco was imported without MUJOCO_GL)."""
    from mujoco.rendering.classic import gl_context
    from mujoco.egl import GLContext
    gl_context.GLContext = GLContext


def gl_backend() -> str:
    """The backend MuJoCo was (or will be) configured with: ``MUJOCO_GL`` as the user set it."""
    return os.environ.get("MUJOCO_GL", "").lower().strip()


def check_backend() -> str:
    """Raise :class:`GaitshiftError` (cause and fix, one line) unless rendering can be attempted.

    Returns the backend name. Call before creating any GL context.
    """
    if _context_failure is not None:
        raise GaitshiftError(
            f"off-screen rendering already failed once in this process ({_context_failure}); "
            "a second attempt could abort the process, so it is not retried: " + install_hint()
        )
    backend = gl_backend()
    gl_module = sys.modules.get("mujoco.rendering.classic.gl_context")
    read = getattr(gl_module, "_MUJOCO_GL", None)
    if not backend and not read:  # nobody chose: EGL, decided now
        backend = default_gl_backend()
        if backend == "egl":
            try:
                _use_egl_context()
            except (ImportError, OSError, AttributeError) as exc:
                raise note_context_failure(exc) from exc
            return backend
    if read is not None and read != gl_backend():
        raise GaitshiftError(
            f"mujoco was imported before MUJOCO_GL was set to {gl_backend()!r} (it read "
            f"MUJOCO_GL={read!r}{', i.e. GLFW, which needs a display' if not read else ''}): "
            "export MUJOCO_GL before starting Python, or leave it unset (gaitshift then uses EGL)"
        )
    if backend in _DISABLED:
        raise GaitshiftError(
            f"rendering is disabled (MUJOCO_GL={backend!r}, set by the user, or unset on a machine "
            "where libEGL does not load): " + install_hint() + ", then run again"
        )
    if backend in _BACKEND_LIBS and not backend_available(backend):
        raise GaitshiftError(
            f"MUJOCO_GL={backend!r} but its libraries ({', '.join(_BACKEND_LIBS[backend])}) "
            "do not load: " + install_hint()
        )
    return backend


def note_context_failure(cause: BaseException) -> GaitshiftError:
    """Remember that context creation failed and return the error to raise (one line)."""
    global _context_failure
    text = " ".join(str(cause).split()) or type(cause).__name__
    _context_failure = text
    return GaitshiftError(
        f"could not create an off-screen OpenGL context with MUJOCO_GL={gl_backend()!r} "
        f"({type(cause).__name__}: {text}): " + install_hint()
    )
