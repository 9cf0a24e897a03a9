"""Headless off-screen rendering of MuJoCo bodies (EGL by default; OSMesa if the user asks).

``OffscreenRenderer`` is a context manager around ``mujoco.Renderer``: it checks the frame size
against the model's off-screen framebuffer, turns context failures into one-line
:class:`GaitshiftError` s that name the fix, and owns its camera (a named model camera, or a free
camera that tracks a body). ``render_frames`` re-renders a saved trajectory (qpos per frame)
without simulating again; ``sample_indices`` decouples the video frame rate from the physics step.
"""
from __future__ import annotations

from collections.abc import Iterator
from types import TracebackType

import mujoco
import numpy as np

from gaitshift.errors import GaitshiftError
from gaitshift.output import egl

#: A model camera of this name (``mode="trackcom"``) is used when no camera is given.
DEFAULT_CAMERA = "track"


def check_frame_size(model: mujoco.MjModel, width: int, height: int) -> None:
    """Raise :class:`GaitshiftError` unless ``width x height`` fits the off-screen framebuffer."""
    if int(width) != width or int(height) != height or width <= 0 or height <= 0:
        raise GaitshiftError(f"frame size must be positive integers, got {width}x{height}")
    buf_w, buf_h = int(model.vis.global_.offwidth), int(model.vis.global_.offheight)
    if width > buf_w or height > buf_h:
        raise GaitshiftError(
            f"frame {width}x{height} is larger than the model's off-screen framebuffer "
            f"{buf_w}x{buf_h}: choose a smaller size or add "
            f'<visual><global offwidth="{max(width, buf_w)}" offheight="{max(height, buf_h)}"/>'
            "</visual> to the model XML"
        )


def _name_list(model: mujoco.MjModel, obj: mujoco.mjtObj, n: int) -> str:
    names = [mujoco.mj_id2name(model, obj, i) or f"#{i}" for i in range(n)]
    return ", ".join(names) if names else "(none)"


def make_camera(
    model: mujoco.MjModel,
    camera: str | int | None = None,
    *,
    track_body: str | int | None = None,
    distance: float | None = None,
    azimuth: float = 90.0,
    elevation: float = -15.0,
) -> mujoco.MjvCamera:
    """An ``MjvCamera``: the model camera ``camera``, or a free camera tracking ``track_body``.

    With neither given: the model camera ``"track"`` if the model has one, else a tracking camera
    on body 1 (the root body of the first tree, i.e. the trunk). Distance defaults to 3x the radius
    of the tracked body's tree (planes excluded). Azimuth 90 looks along +y (a side view of +x).
    """
    cam = mujoco.MjvCamera()
    if camera is None and track_body is None and mujoco.mj_name2id(
        model, mujoco.mjtObj.mjOBJ_CAMERA, DEFAULT_CAMERA
    ) >= 0:
        camera = DEFAULT_CAMERA
    if camera is not None:
        cam_id = (
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            if isinstance(camera, str)
            else int(camera)
        )
        if not 0 <= cam_id < model.ncam:
            raise GaitshiftError(
                f"no camera {camera!r} in the model; its cameras are: "
                f"{_name_list(model, mujoco.mjtObj.mjOBJ_CAMERA, model.ncam)}"
            )
        cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = cam_id
        return cam
    body = 1 if track_body is None else track_body
    body_id = (
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body) if isinstance(body, str) else body
    )
    if not 0 <= body_id < model.nbody:
        raise GaitshiftError(
            f"no body {body!r} to track; the model's bodies are: "
            f"{_name_list(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)}"
        )
    mujoco.mjv_defaultFreeCamera(model, cam)
    if body_id > 0:
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = body_id
    cam.distance = _tree_radius(model, body_id) * 3.0 if distance is None else float(distance)
    cam.azimuth = azimuth
    cam.elevation = elevation
    return cam


def _tree_radius(model: mujoco.MjModel, body_id: int) -> float:
    """Radius (m) of the geoms of ``body_id``'s kinematic tree at qpos0, planes excluded."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    root = model.body_rootid[body_id] if body_id > 0 else 0
    centre = data.xpos[body_id]
    sel = (model.body_rootid[model.geom_bodyid] == root) & (
        model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE
    )
    if not np.any(sel):
        return max(float(model.stat.extent), 0.2)
    reach = np.linalg.norm(data.geom_xpos[sel] - centre, axis=1) + model.geom_rbound[sel]
    return max(float(reach.max()), 0.1)


class OffscreenRenderer:
    """Render RGB frames of ``model`` off-screen; use as ``with OffscreenRenderer(...) as r:``.

    ``shadows``/``reflections``: ``None`` keeps MuJoCo's defaults (on). Turning shadows off is
    ~5x faster under Mesa llvmpipe on a CPU. ``track_body`` (a body name) selects a free camera
    that follows that body; ``camera`` a model camera (see :func:`make_camera`).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        width: int = 640,
        height: int = 480,
        camera: str | int | None = None,
        track_body: str | int | None = None,
        distance: float | None = None,
        azimuth: float = 90.0,
        elevation: float = -15.0,
        shadows: bool | None = None,
        reflections: bool | None = None,
    ) -> None:
        check_frame_size(model, width, height)
        self.model = model
        self.width = int(width)
        self.height = int(height)
        self.camera = make_camera(
            model, camera, track_body=track_body, distance=distance,
            azimuth=azimuth, elevation=elevation,
        )
        self._data = mujoco.MjData(model)  # scratch state for render_qpos
        egl.check_backend()
        try:
            self._renderer: mujoco.Renderer | None = mujoco.Renderer(
                model, height=self.height, width=self.width
            )
        except Exception as exc:  # ImportError, RuntimeError, mujoco.FatalError: no GL context
            raise egl.note_context_failure(exc) from exc
        flags = self._renderer.scene.flags
        if shadows is not None:
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
        if reflections is not None:
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = bool(reflections)
        self._scene_option = mujoco.MjvOption()

    @property
    def closed(self) -> bool:
        return self._renderer is None

    def _live(self) -> mujoco.Renderer:
        if self._renderer is None:
            raise GaitshiftError("the renderer is closed; render inside its 'with' block")
        return self._renderer

    def render(self, data: mujoco.MjData, *, out: np.ndarray | None = None) -> np.ndarray:
        """An (height, width, 3) uint8 frame of ``data`` (positions must be current: mj_step or
        mj_forward/mj_fwdPosition has run)."""
        renderer = self._live()
        renderer.update_scene(data, camera=self.camera, scene_option=self._scene_option)
        return renderer.render(out=out)

    def render_qpos(self, qpos: np.ndarray, *, out: np.ndarray | None = None) -> np.ndarray:
        """Render the configuration ``qpos`` (shape (nq,)) without simulating."""
        qpos = np.asarray(qpos, dtype=np.float64)
        if qpos.shape != (self.model.nq,):
            raise GaitshiftError(f"qpos has shape {qpos.shape}, the model needs ({self.model.nq},)")
        self._data.qpos[:] = qpos
        mujoco.mj_fwdPosition(self.model, self._data)
        return self.render(self._data, out=out)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def check_trajectory(model: mujoco.MjModel, times: np.ndarray | None, qpos: np.ndarray) -> None:
    """Shapes where data enters: qpos (T, nq); times (T,) finite and non-decreasing."""
    if qpos.ndim != 2 or qpos.shape[1] != model.nq:
        raise GaitshiftError(f"qpos has shape {qpos.shape}, expected (T, {model.nq}) for this model")
    if times is not None:
        if times.shape != (qpos.shape[0],):
            raise GaitshiftError(f"times has shape {times.shape}, expected ({qpos.shape[0]},)")
        if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
            raise GaitshiftError("times must be finite and non-decreasing")


def check_fps(fps: float) -> float:
    if not np.isfinite(fps) or fps <= 0:
        raise GaitshiftError(f"fps must be a positive number, got {fps}")
    return float(fps)


def sample_indices(times: np.ndarray, fps: float) -> np.ndarray:
    """Row indices of ``times`` to show at ``fps``: for each frame time t0 + k/fps (k = 0, 1, ...,
    up to times[-1]) the first row at or after it, the row a live loop reaches first (see
    ``video.FrameClock``). Physics step and frame rate are independent."""
    fps = check_fps(fps)
    times = np.asarray(times, dtype=np.float64)
    if times.ndim != 1 or times.size == 0:
        raise GaitshiftError("times must be a non-empty 1-D array")
    tol = 1e-9 / fps
    n_frames = int(np.floor((times[-1] - times[0]) * fps + 1e-9)) + 1
    frame_times = times[0] + np.arange(n_frames) / fps
    idx = np.searchsorted(times, frame_times - tol, side="left")
    return np.clip(idx, 0, times.size - 1)


def render_frames(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    *,
    width: int = 640,
    height: int = 480,
    camera: str | int | None = None,
    track_body: str | int | None = None,
    every: int = 1,
    indices: np.ndarray | None = None,
    shadows: bool | None = None,
) -> Iterator[np.ndarray]:
    """Yield one (height, width, 3) uint8 frame per ``every``-th row of ``qpos`` (T, nq), or per
    row in ``indices`` (e.g. from :func:`sample_indices`). The renderer lives as long as the
    iterator (close it, or exhaust it, to free the GL context)."""
    qpos = np.asarray(qpos, dtype=np.float64)
    check_trajectory(model, None, qpos)
    if indices is None:
        if every < 1:
            raise GaitshiftError(f"every must be >= 1, got {every}")
        indices = np.arange(0, qpos.shape[0], every)
    with OffscreenRenderer(
        model, width=width, height=height, camera=camera, track_body=track_body, shadows=shadows
    ) as renderer:
        for i in indices:
            yield renderer.render_qpos(qpos[int(i)])
