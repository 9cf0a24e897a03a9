"""Rerun recordings (.rrd) of an episode: 3-D scene, time series, footfall, camera frames.

Everything is logged on one simulation-time timeline (``sim_time``, seconds) into an explicit
``rr.RecordingStream`` that saves to a file (no viewer is spawned). Static geometry is logged once
(``static=True``), built from the MjModel's geoms; per-step data goes out with ``send_columns``,
one call per entity for the whole episode, never one call per scalar.

Entity layout (``P`` = ``prefix``, default empty)::

    P/scene/world/<shape>     static geoms fixed to the world (the floor), one entity per shape
    P/scene/<shape>           moving geoms: sizes and colours static, world poses per step
                              (<shape> = boxes, ellipsoids, capsules, cylinders; instance labels
                              are the geom names, planes are thin boxes)
    P/scene/meshes/<geom>     a mesh geom: static Mesh3D in the mesh frame + Transform3D per step
    P/series/<name>           Scalars per step ((T,) -> one line, (T, k) -> k lines)
    P/footfall/<leg>          StateChange "stance"/"swing" at each transition (foot contacts)
    P/footfall_cpg/<leg>      the same from the CPG phases (sin theta < 0), where theta is a series
    P/camera/image            EncodedImage (JPEG) per video frame, optional
    reduced/<name>            Scalars of a reduced-model run on the same timeline, optional
    reduced/footfall/<leg>    its stance from its phases, where it has theta

The footfall entities are Hildebrand gait diagrams in the blueprint's state-timeline views: the
body's real footfalls, its controller's intent and the reduced model, one above the other.

Why not ``rerun-loader-mjcf`` (1.0.1, PyPI): it skips untextured planes (our floor), ties the scene
to rerun's unstable implicit ``tf#`` frames, logs its initial pose on the log-time timeline, and adds
a third-party dependency that follows rerun's API changes; the mapping below is ~200 lines.

Why one entity per shape type and not per body: the Python SDK spends ~0.3 ms on every archetype
it builds and every log/send_columns call, so ~30 per-body entities cost more than a 5 s episode's
10 % budget; grouping by shape makes the scene ~6 entities whatever the body.
"""
from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from typing import Any

import imageio.v3 as iio
import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from gaitshift.errors import GaitshiftError
from gaitshift.output.render import check_trajectory
from gaitshift.output.video import finish_output, prepare_output

TIMELINE = "sim_time"
APPLICATION_ID = "gaitshift"
_G = mujoco.mjtGeom
_VISIBLE_GROUPS = 3  # MuJoCo shows geom groups 0, 1, 2 by default


# -- helpers ------------------------------------------------------------------------------------
def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_\-]", "_", name)


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, n: int, stem: str) -> list[str]:
    out: list[str] = []
    seen: set[str] = set()
    for i in range(n):
        name = _safe(mujoco.mj_id2name(model, obj, i) or f"{stem}{i}")
        if name in seen:
            name = f"{name}_{i}"
        seen.add(name)
        out.append(name)
    return out


def _join(*parts: str) -> str:
    return "/" + "/".join(p.strip("/") for p in parts if p and p.strip("/"))


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions are (w, x, y, z); rerun's are (x, y, z, w)."""
    q = np.asarray(q)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def _geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The geom's colour in 0..255: its material's rgba (times the mean texture colour, so a
    checker floor keeps its tone), else the geom's own rgba."""
    mat = int(model.geom_matid[g])
    if mat < 0:
        rgba = model.geom_rgba[g].copy()
    else:
        rgba = model.mat_rgba[mat].copy()
        tex = int(model.mat_texid[mat, int(mujoco.mjtTextureRole.mjTEXROLE_RGB)])
        if tex >= 0:
            adr, nch = int(model.tex_adr[tex]), int(model.tex_nchannel[tex])
            n = int(model.tex_width[tex] * model.tex_height[tex] * nch)
            texels = model.tex_data[adr:adr + n].reshape(-1, nch)[:, :3]
            if texels.size:
                rgba[:3] *= texels.mean(axis=0) / 255.0
    return np.clip(np.round(rgba * 255), 0, 255).astype(np.uint8)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross is several times slower on small trailing axes (it moves axes around)
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def _qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by wxyz quaternions q (..., 4), vectorised."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of wxyz quaternions, vectorised."""
    aw, av, bw, bv = a[..., :1], a[..., 1:], b[..., :1], b[..., 1:]
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    return np.concatenate([w, aw * bv + bw * av + _cross(av, bv)], axis=-1)


#: MuJoCo geom type -> rerun shape entity; planes are drawn as thin boxes.
SHAPES = {
    int(_G.mjGEOM_BOX): "boxes", int(_G.mjGEOM_PLANE): "boxes",
    int(_G.mjGEOM_SPHERE): "ellipsoids", int(_G.mjGEOM_ELLIPSOID): "ellipsoids",
    int(_G.mjGEOM_CAPSULE): "capsules", int(_G.mjGEOM_CYLINDER): "cylinders",
    int(_G.mjGEOM_MESH): "meshes",
}
_PLANE_HALF_THICKNESS = 1e-3


def drawn_geoms(model: mujoco.MjModel) -> list[int]:
    """Geoms MuJoCo shows by default (groups 0-2, not transparent) of a type we can draw
    (heightfields and SDFs are left out)."""
    return [g for g in range(model.ngeom)
            if model.geom_group[g] < _VISIBLE_GROUPS and model.geom_rgba[g, 3] > 0
            and int(model.geom_type[g]) in SHAPES
            and (int(model.geom_type[g]) != _G.mjGEOM_MESH or model.geom_dataid[g] >= 0)]


def geom_world_poses(model: mujoco.MjModel, xpos: np.ndarray, xquat: np.ndarray,
                     geoms: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """World positions (T, n, 3) and wxyz quaternions (T, n, 4) of ``geoms`` from body poses."""
    ids = np.asarray(geoms, dtype=int)
    b = model.geom_bodyid[ids]
    bq = xquat[:, b]
    pos = xpos[:, b] + _qrot(bq, np.broadcast_to(model.geom_pos[ids], bq.shape[:-1] + (3,)))
    quat = _qmul(bq, np.broadcast_to(model.geom_quat[ids], bq.shape))
    return pos, quat


def _shape_fields(model: mujoco.MjModel, geoms: Sequence[int], shape: str,
                  pos: np.ndarray, quat: np.ndarray) -> tuple[dict, dict]:
    """(static fields, posed fields) of one rerun shape archetype for ``geoms`` at world poses
    pos (..., n, 3) and quat (..., n, 4) wxyz."""
    ids = np.asarray(geoms, dtype=int)
    size = model.geom_size[ids].astype(np.float64)
    kind = model.geom_type[ids]
    static: dict = {"colors": np.stack([_geom_rgba(model, g) for g in ids]),
                    "show_labels": False, "fill_mode": "solid"}
    q = wxyz_to_xyzw(quat)
    if shape == "boxes":
        plane = kind == _G.mjGEOM_PLANE
        half = size.copy()
        half[plane, 0] = np.where(size[plane, 0] > 0, size[plane, 0], 20.0)  # 0 = infinite
        half[plane, 1] = np.where(size[plane, 1] > 0, size[plane, 1], 20.0)
        half[plane, 2] = _PLANE_HALF_THICKNESS
        offset = np.zeros_like(pos)
        offset[..., plane, 2] = -_PLANE_HALF_THICKNESS  # the plane's top face at z = 0
        static["half_sizes"] = half
        return static, {"centers": pos + _qrot(quat, offset), "quaternions": q}
    if shape == "ellipsoids":
        sphere = kind == _G.mjGEOM_SPHERE
        half = size.copy()
        half[sphere] = size[sphere, :1]
        static["half_sizes"] = half
        return static, {"centers": pos, "quaternions": q}
    static["lengths"] = 2.0 * size[:, 1]
    static["radii"] = size[:, 0]
    if shape == "capsules":
        # rerun: a capsule starts at its translation and runs `length` along its local +z
        axis = np.zeros_like(pos)
        axis[..., 2] = size[:, 1]
        return static, {"translations": pos - _qrot(quat, axis), "quaternions": q}
    return static, {"centers": pos, "quaternions": q}  # cylinders


_ARCHETYPES = {"boxes": rr.Boxes3D, "ellipsoids": rr.Ellipsoids3D, "capsules": rr.Capsules3D,
               "cylinders": rr.Cylinders3D}


def body_poses(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions (T, nbody, 3) and wxyz quaternions (T, nbody, 4) of every body."""
    data = mujoco.MjData(model)
    xpos = np.empty((qpos.shape[0], model.nbody, 3))
    xquat = np.empty((qpos.shape[0], model.nbody, 4))
    for k, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        xpos[k] = data.xpos
        xquat[k] = data.xquat
    return xpos, xquat


def _time(times: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(times, dtype=np.float64))]


# -- logging onto an open stream ----------------------------------------------------------------
def _check_pose(model: mujoco.MjModel, n: int, xpos: np.ndarray, xquat: np.ndarray) -> None:
    if xpos.shape != (n, model.nbody, 3) or xquat.shape != (n, model.nbody, 4):
        raise GaitshiftError(
            f"body_pose has shapes {xpos.shape} and {xquat.shape}, expected "
            f"({n}, {model.nbody}, 3) and ({n}, {model.nbody}, 4) (data.xpos, data.xquat per step)"
        )


def log_scene(
    rec: rr.RecordingStream,
    model: mujoco.MjModel,
    times: np.ndarray,
    qpos: np.ndarray | None = None,
    *,
    body_pose: tuple[np.ndarray, np.ndarray] | None = None,
    prefix: str = "",
) -> list[str]:
    """Static geometry once, then the world pose of every moving geom per row of ``times``.

    Poses come from ``body_pose`` = (xpos (T, nbody, 3), xquat (T, nbody, 4) wxyz), i.e.
    ``data.xpos``/``data.xquat`` copied each step, or else from ``qpos`` (T, nq) by
    forward kinematics. Row k must be the kinematics of the state at ``times[k]``; note that
    after ``mj_step`` data.xpos/xquat are those of the time and qpos *before* that step.
    Returns the entity paths logged.
    """
    times = np.asarray(times, dtype=np.float64)
    if body_pose is not None:
        xpos, xquat = (np.asarray(a, dtype=np.float64) for a in body_pose)
        _check_pose(model, times.shape[0], xpos, xquat)
    elif qpos is not None:
        qpos = np.asarray(qpos, dtype=np.float64)
        check_trajectory(model, times, qpos)
        xpos, xquat = body_poses(model, qpos)
    else:
        raise GaitshiftError("log_scene needs qpos or body_pose")
    root = _join(prefix, "scene")
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    geom_names = _names(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom, "geom")
    geoms = drawn_geoms(model)
    fixed = {g for g in geoms if model.body_weldid[model.geom_bodyid[g]] == 0
             and model.body_mocapid[model.geom_bodyid[g]] < 0}
    paths: list[str] = []
    index = _time(times)
    for shape, arch in _ARCHETYPES.items():
        of_shape = [g for g in geoms if SHAPES[int(model.geom_type[g])] == shape]
        for moving, group in ((False, [g for g in of_shape if g in fixed]),
                              (True, [g for g in of_shape if g not in fixed])):
            if not group:
                continue
            pos, quat = geom_world_poses(model, xpos if moving else xpos[:1],
                                         xquat if moving else xquat[:1], group)
            static, posed = _shape_fields(model, group, shape, pos, quat)
            static["labels"] = [geom_names[g] for g in group]
            path = _join(root, shape) if moving else _join(root, "world", shape)
            if not moving:
                rec.log(path, arch(**static, **{k: v[0] for k, v in posed.items()}), static=True)
            else:
                rec.log(path, arch(**static), static=True)
                n = len(group)
                cols = arch.columns(**{k: v.reshape(-1, v.shape[-1]) for k, v in posed.items()})
                rec.send_columns(path, indexes=index, columns=cols.partition(np.full(times.size, n)))
            paths.append(path)
    meshes = [g for g in geoms if SHAPES[int(model.geom_type[g])] == "meshes"]
    if meshes:
        pos, quat = geom_world_poses(model, xpos, xquat, meshes)
        for j, g in enumerate(meshes):
            m = int(model.geom_dataid[g])
            va, vn = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
            fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
            path = _join(root, "meshes", geom_names[g])
            rec.log(path, rr.Mesh3D(vertex_positions=model.mesh_vert[va:va + vn],
                                    triangle_indices=model.mesh_face[fa:fa + fn],
                                    albedo_factor=_geom_rgba(model, g)), static=True)
            if g in fixed:
                rec.log(path, rr.Transform3D(translation=pos[0, j],
                                             quaternion=wxyz_to_xyzw(quat[0, j])), static=True)
            else:
                rec.send_columns(path, indexes=index, columns=rr.Transform3D.columns(
                    translation=pos[:, j], quaternion=wxyz_to_xyzw(quat[:, j])))
            paths.append(path)
    return paths


def _as_2d(name: str, values: np.ndarray, n: int) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n:
        raise GaitshiftError(f"series {name!r} has shape {np.shape(values)}, expected ({n},) or ({n}, k)")
    return arr


def log_series(
    rec: rr.RecordingStream,
    times: np.ndarray,
    series: Mapping[str, np.ndarray],
    *,
    root: str = "series",
    prefix: str = "",
    leg_names: Sequence[str] | None = None,
) -> list[str]:
    """One ``send_columns`` per series, at ``prefix/root/<name>``: (T,) is one line, (T, k) k lines (named after the legs
    when k equals their number). Returns the entity paths."""
    times = np.asarray(times, dtype=np.float64)
    paths = []
    for name, values in series.items():
        arr = _as_2d(name, values, times.shape[0])
        path = _join(prefix, root, _safe(name))
        k = arr.shape[1]
        # a series beside the body's in the same plot (the reduced model's) says whose it is; the
        # body's single lines are named after their entity, several need names
        who = "" if root == "series" else f"{root} "
        if k > 1 or who:
            if k == 1:
                labels = [f"{who}{name}"]
            elif leg_names is not None and k == len(leg_names):
                labels = [f"{who}{name} {leg}" for leg in leg_names]
            else:
                labels = [f"{who}{name}[{j}]" for j in range(k)]
            rec.log(path, rr.SeriesLines(names=labels), static=True)
        rec.send_columns(path, indexes=_time(times),
                         columns=rr.Scalars.columns(scalars=arr if k > 1 else arr[:, 0]))
        paths.append(path)
    return paths


def log_footfall(
    rec: rr.RecordingStream,
    times: np.ndarray,
    footfall: np.ndarray,
    leg_names: Sequence[str],
    *,
    prefix: str = "",
    entity: str = "footfall",
) -> list[str]:
    """Stance/swing per leg as ``StateChange`` rows at the first step and at each transition,
    under ``prefix/entity/<leg>``: one lane per leg, so a state-timeline view of ``entity`` is a
    Hildebrand gait diagram (stance bars per leg over time)."""
    times = np.asarray(times, dtype=np.float64)
    footfall = np.asarray(footfall, dtype=bool)
    if footfall.ndim != 2 or footfall.shape != (times.shape[0], len(leg_names)):
        raise GaitshiftError(
            f"footfall has shape {footfall.shape}, expected ({times.shape[0]}, {len(leg_names)})"
        )
    paths = []
    for j, leg in enumerate(leg_names):
        col = footfall[:, j]
        rows = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
        path = _join(prefix, entity, _safe(leg))
        rec.send_columns(path, indexes=_time(times[rows]), columns=rr.StateChange.columns(
            state=np.where(col[rows], "stance", "swing").tolist()))
        paths.append(path)
    return paths


def encode_jpeg(frame: np.ndarray, quality: int = 85) -> bytes:
    return iio.imwrite("<bytes>", np.asarray(frame, dtype=np.uint8), extension=".jpeg",
                       quality=quality)


def log_frames(
    rec: rr.RecordingStream,
    frame_times: np.ndarray,
    frames: Sequence[np.ndarray | bytes],
    *,
    prefix: str = "",
    quality: int = 85,
) -> str:
    """Camera frames as JPEG ``EncodedImage`` s (arrays are encoded here; bytes are taken as JPEG)."""
    frame_times = np.asarray(frame_times, dtype=np.float64)
    if frame_times.shape != (len(frames),):
        raise GaitshiftError(f"{len(frames)} frames but {frame_times.shape} frame times")
    blobs = [f if isinstance(f, bytes) else encode_jpeg(f, quality) for f in frames]
    path = _join(prefix, "camera", "image")
    rec.send_columns(path, indexes=_time(frame_times), columns=rr.EncodedImage.columns(
        blob=blobs, media_type=["image/jpeg"] * len(blobs)))
    return path


FOOTFALL_CPG = "footfall_cpg"
"""Entity of the body's stance from its CPG phases (``footfall`` holds the foot contacts)."""


def phase_stance(theta: np.ndarray) -> np.ndarray:
    """Stance from oscillator phases, sin theta < 0 (the models' convention, docs/models.md)."""
    return np.sin(np.asarray(theta, dtype=np.float64)) < 0.0


# -- blueprint ----------------------------------------------------------------------------------
def group_series(names: Sequence[str]) -> dict[str, list[str]]:
    """Default plot groups by name: phases (sin theta, phase), the unwrapped phase angle theta (rad,
    its own plot: it grows by 2 pi a stride, and beside sin theta in [-1, 1] it flattened that),
    loads (load, N), foot heights (sole), trunk (the rest)."""
    groups: dict[str, list[str]] = {"phases": [], "phase angle θ (rad, unwrapped)": [], "loads": [],
                                    "foot heights": [], "trunk": []}
    for name in names:
        low = name.lower()
        if low == "theta":
            groups["phase angle θ (rad, unwrapped)"].append(name)
        elif "theta" in low or "phase" in low:
            groups["phases"].append(name)
        elif "sole" in low:
            groups["foot heights"].append(name)
        elif "load" in low or re.fullmatch(r"n(_.*)?", low):
            groups["loads"].append(name)
        else:
            groups["trunk"].append(name)
    return groups


def make_blueprint(
    series_names: Sequence[str],
    *,
    reduced_names: Sequence[str] = (),
    has_scene: bool = True,
    has_footfall: bool = True,
    has_cpg_footfall: bool = False,
    has_reduced_footfall: bool = False,
    has_frames: bool = False,
    prefix: str = "",
    groups: Mapping[str, Sequence[str]] | None = None,
) -> rrb.Blueprint:
    """3-D view, camera, footfall on the left; phases, loads, trunk plots on the right (reduced
    series of the same name share the embodied series' plot)."""
    groups = group_series(list(series_names) + [n for n in reduced_names if n not in series_names]) \
        if groups is None else groups
    left: list[rrb.View] = []
    if has_scene:
        left.append(rrb.Spatial3DView(origin=_join(prefix, "scene"), name="body"))
    if has_frames:
        left.append(rrb.Spatial2DView(origin=_join(prefix, "camera"), name="camera"))
    if has_footfall:
        left.append(rrb.StateTimelineView(origin=_join(prefix, "footfall"), name="gait diagram: foot contacts"))
    # the controller's intent and the reduced model beside the body's real footfalls
    if has_cpg_footfall:
        left.append(rrb.StateTimelineView(origin=_join(prefix, FOOTFALL_CPG), name="gait diagram: CPG phases"))
    if has_reduced_footfall:
        left.append(rrb.StateTimelineView(origin=_join("reduced", "footfall"),
                                          name="gait diagram: reduced model"))
    right: list[rrb.View] = []
    for title, names in groups.items():
        contents = [_join(prefix, "series", _safe(n)) for n in names if n in series_names]
        contents += [_join("reduced", _safe(n)) for n in names if n in reduced_names]
        if contents:
            right.append(rrb.TimeSeriesView(origin="/", contents=contents, name=title))
    columns = [rrb.Vertical(*views) for views in (left, right) if views]
    return rrb.Blueprint(rrb.Horizontal(*columns), collapse_panels=True)


# -- one call per episode -----------------------------------------------------------------------
def scene_rows(times: np.ndarray, scene_fps: float | None) -> slice:
    """Every n-th row, n = max(1, floor(rows per second / scene_fps)); all rows for None."""
    if scene_fps is None or times.size < 2:
        return slice(None)
    if not np.isfinite(scene_fps) or scene_fps <= 0:
        raise GaitshiftError(f"scene_fps must be a positive number or None, got {scene_fps}")
    span = float(times[-1] - times[0])
    rate = (times.size - 1) / span if span > 0 else float("inf")
    return slice(None, None, max(1, int(np.floor(rate / scene_fps + 1e-9))))



def write_recording(
    path: str | os.PathLike[str],
    model: mujoco.MjModel | None,
    times: np.ndarray,
    qpos: np.ndarray | None,
    series: Mapping[str, np.ndarray],
    footfall: np.ndarray | None = None,
    leg_names: Sequence[str] | None = None,
    *,
    frames: tuple[np.ndarray, Sequence[np.ndarray | bytes]] | None = None,
    body_pose: tuple[np.ndarray, np.ndarray] | None = None,
    reduced: Mapping[str, np.ndarray] | None = None,
    reduced_times: np.ndarray | None = None,
    scene_fps: float | None = 50.0,
    recording_name: str | None = None,
    blueprint: bool = True,
    properties: Mapping[str, Any] | None = None,
) -> None:
    """Save one episode as a rerun recording at ``path`` (.rrd), written under a temporary name
    and renamed when complete.

    ``times`` (T,) s; ``qpos`` (T, nq) or None; ``body_pose`` = (xpos (T, nbody, 3), xquat
    (T, nbody, 4)) copied from MjData each step, which saves the forward kinematics (no 3-D scene
    when both are None); ``series`` name -> (T,) or (T, k);
    ``footfall`` (T, n_legs) bool, True = stance, with ``leg_names``; ``frames`` =
    (frame_times (F,), F images (H, W, 3) uint8 or JPEG bytes); ``reduced`` name -> (R,) or (R, k)
    on ``reduced_times`` (R,) (default: ``times``), logged under ``reduced/``. The 3-D scene is
    logged on every ``max(1, floor(rate / scene_fps))``-th row (``rate`` = rows per simulated
    second; ``None``: every row): 50 Hz is smooth in the viewer and halves the cost of a 100 Hz
    record. Time series and footfall always keep every row. ``properties`` (name -> value: what
    produced the recording) are sent as the recording's "gaitshift" property, a number or a string
    as itself and anything else as JSON text.
    """
    times = np.asarray(times, dtype=np.float64)
    if times.ndim != 1 or times.size == 0:
        raise GaitshiftError(f"times must be a non-empty 1-D array, got shape {times.shape}")
    has_scene = qpos is not None or body_pose is not None
    if has_scene:
        if model is None:
            raise GaitshiftError("qpos or body_pose given without its model")
        if body_pose is not None:
            _check_pose(model, times.shape[0], np.asarray(body_pose[0]), np.asarray(body_pose[1]))
        else:
            check_trajectory(model, times, np.asarray(qpos))
    if footfall is not None:
        if leg_names is None:
            raise GaitshiftError("footfall needs leg_names (one per column)")
        if np.shape(footfall) != (times.shape[0], len(leg_names)):
            raise GaitshiftError(f"footfall has shape {np.shape(footfall)}, expected "
                                 f"({times.shape[0]}, {len(leg_names)})")
    if frames is not None and np.shape(frames[0]) != (len(frames[1]),):
        raise GaitshiftError(f"{len(frames[1])} frames but {np.shape(frames[0])} frame times")
    for name, values in series.items():
        _as_2d(name, values, times.shape[0])
    r_times = times if reduced_times is None else np.asarray(reduced_times, dtype=np.float64)
    for name, values in (reduced or {}).items():
        _as_2d(f"reduced/{name}", values, r_times.shape[0])
    rows = scene_rows(times, scene_fps)
    final, tmp = prepare_output(path, (".rrd",))

    cpg_footfall = leg_names is not None and "theta" in series
    reduced_footfall = leg_names is not None and bool(reduced) and "theta" in reduced
    bp = make_blueprint(
        list(series), reduced_names=list(reduced or {}), has_scene=has_scene,
        has_footfall=footfall is not None, has_frames=frames is not None,
        has_cpg_footfall=cpg_footfall, has_reduced_footfall=reduced_footfall,
    ) if blueprint else None
    rec = rr.RecordingStream(APPLICATION_ID)
    try:
        rec.save(tmp, default_blueprint=bp)
        if recording_name:
            rec.send_recording_name(recording_name)
        if properties:
            rec.send_property("gaitshift", rr.AnyValues(**{
                k: v if isinstance(v, (str, int, float)) and not isinstance(v, bool) else json.dumps(v, sort_keys=True, default=str)
                for k, v in properties.items()}))
        if has_scene:
            log_scene(rec, model, times[rows], None if qpos is None else np.asarray(qpos)[rows],
                      body_pose=None if body_pose is None else
                      (np.asarray(body_pose[0])[rows], np.asarray(body_pose[1])[rows]))
        log_series(rec, times, series, leg_names=leg_names)
        if footfall is not None:
            log_footfall(rec, times, footfall, leg_names)
        if cpg_footfall:
            log_footfall(rec, times, phase_stance(series["theta"]), leg_names, entity=FOOTFALL_CPG)
        if reduced_footfall:
            log_footfall(rec, r_times, phase_stance(reduced["theta"]), leg_names, prefix="reduced")
        if frames is not None:
            log_frames(rec, frames[0], frames[1])
        if reduced:
            log_series(rec, r_times, reduced, root="reduced", leg_names=leg_names)
        rec.flush()
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    rec.disconnect()  # closes the file sink and writes the footer
    finish_output(tmp, final)
