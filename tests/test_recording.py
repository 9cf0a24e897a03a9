"""Rerun recordings read back (rerun.chunk.RrdReader) with the expected entities, one row per
logged step, the values that went in, and the geometry in the right place."""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from gaitshift.errors import GaitshiftError
from gaitshift.output import recording
from gaitshift.output.recording import make_blueprint, write_recording

XML = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  .1 0 0  0 .1 0  0 0 .1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="3 3 .1" rgba=".2 .3 .4 1"/>
    <body name="trunk" pos="0 0 .3">
      <freejoint/>
      <geom name="box" type="box" size=".1 .05 .02"/>
      <geom name="ball" type="sphere" size=".03" pos="0 0 .05"/>
      <geom name="egg" type="ellipsoid" size=".03 .02 .01" pos="0 .05 0"/>
      <geom name="can" type="cylinder" size=".02 .04" pos="0 -.05 0"/>
      <geom name="tet" type="mesh" mesh="tet" pos="-.1 0 0"/>
      <geom name="hidden" type="sphere" size=".01" group="4"/>
      <body name="leg" pos=".1 0 0">
        <joint name="hinge" type="hinge" axis="0 1 0"/>
        <geom name="shin" type="capsule" fromto="0 0 0 .2 0 0" size=".02"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
LEGS = ["L", "R"]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(XML)


def _episode(model: mujoco.MjModel, steps: int = 200):
    data = mujoco.MjData(model)
    times, qpos, xpos, xquat = [], [], [], []
    data.qvel[3:6] = [0.3, 0.5, 1.0]  # tumble so the quaternions are not trivial
    mujoco.mj_forward(model, data)
    for k in range(steps):
        # mj_step computes kinematics before integrating: afterwards data.xpos/xquat belong to
        # the time and qpos *before* the step.
        times.append(data.time)
        qpos.append(data.qpos.copy())
        mujoco.mj_step(model, data)
        xpos.append(data.xpos.copy())
        xquat.append(data.xquat.copy())
    times = np.array(times)
    theta = 2 * np.pi * 1.5 * times[:, None] + np.array([0.0, np.pi])
    series = {
        "theta": np.mod(theta, 2 * np.pi), "sin_theta": np.sin(theta),
        "load_model": 1 + np.cos(theta), "g_x": np.sin(times), "speed": times.copy(),
    }
    footfall = np.sin(theta) < 0
    return times, np.array(qpos), (np.array(xpos), np.array(xquat)), series, footfall


def _chunks(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        out.setdefault(chunk.entity_path, []).append(chunk)
    return out


def _column(chunks: list, name: str) -> list:
    values = []
    for c in chunks:
        if c.is_static:
            continue
        rb = c.to_record_batch()
        rows = rb.column(rb.schema.names.index(name)).to_pylist()
        values += [r[0] if isinstance(r, list) and len(r) == 1 else r for r in rows]  # 1 instance
    return values


def _rows(chunks: list) -> int:
    return sum(c.num_rows for c in chunks if not c.is_static)


def _static(chunks: list, name: str) -> list:
    for c in chunks:
        if c.is_static:
            rb = c.to_record_batch()
            if name in rb.schema.names:
                return rb.column(rb.schema.names.index(name)).to_pylist()[0]
    raise KeyError(name)


def test_recording_reads_back_with_entities_rows_and_values(model, tmp_path):
    times, qpos, _, series, footfall = _episode(model)
    red_t = times[::4]
    reduced = {"theta": series["theta"][::4], "g_x": series["g_x"][::4] * 0.5}
    out = tmp_path / "ep.rrd"
    write_recording(out, model, times, qpos, series, footfall, LEGS,
                    reduced=reduced, reduced_times=red_t, scene_fps=None)
    assert [p.name for p in tmp_path.iterdir()] == ["ep.rrd"]  # no temporary left behind
    ch = _chunks(out)
    expected = {
        "/scene/world/boxes", "/scene/boxes", "/scene/ellipsoids", "/scene/capsules",
        "/scene/cylinders", "/scene/meshes/tet", "/footfall/L", "/footfall/R", "/reduced/theta",
        "/reduced/g_x",
    } | {f"/series/{k}" for k in series}
    assert expected <= set(ch)
    # instance labels are the geom names; group 4 ("hidden") is not drawn, as in MuJoCo
    assert _static(ch["/scene/ellipsoids"], "Ellipsoids3D:labels") == ["ball", "egg"]
    assert _static(ch["/scene/world/boxes"], "Boxes3D:labels") == ["floor"]
    # one row per logged step, on the simulation-time timeline
    for key in series:
        assert _rows(ch[f"/series/{key}"]) == times.size
        assert all("sim_time" in c.timeline_names for c in ch[f"/series/{key}"] if not c.is_static)
    for shape in ("boxes", "ellipsoids", "capsules", "cylinders", "meshes/tet"):
        assert _rows(ch[f"/scene/{shape}"]) == times.size
    assert _rows(ch["/reduced/theta"]) == red_t.size
    # values round-trip: a (T,) series, a (T, 2) series
    np.testing.assert_allclose(np.array(_column(ch["/series/g_x"], "Scalars:scalars")), series["g_x"])
    np.testing.assert_allclose(np.array(_column(ch["/series/theta"], "Scalars:scalars")), series["theta"])
    np.testing.assert_allclose(np.array(_column(ch["/reduced/g_x"], "Scalars:scalars")), reduced["g_x"])
    # footfall: one StateChange per transition (plus the first step)
    n_changes = 1 + np.count_nonzero(footfall[1:, 0] != footfall[:-1, 0])
    states = _column(ch["/footfall/L"], "StateChange:state")
    assert len(states) == n_changes
    assert states[0] == ("stance" if footfall[0, 0] else "swing")
    assert set(states) == {"stance", "swing"}
    # gait diagrams: the CPG's stance (sin theta < 0) for the body and for the reduced run
    for path, th in (("/footfall_cpg/R", series["theta"][:, 1]), ("/reduced/footfall/R", reduced["theta"][:, 1])):
        st = np.sin(th) < 0
        states = _column(ch[path], "StateChange:state")
        assert len(states) == 1 + np.count_nonzero(st[1:] != st[:-1])
        assert states[0] == ("stance" if st[0] else "swing")
    # a blueprint travels with the recording
    assert len(RrdReader(out).blueprints()) == 1


def test_blueprint_shows_the_three_gait_diagrams_one_above_the_other():
    left = make_blueprint(["theta", "g_x"], reduced_names=["theta"], has_cpg_footfall=True,
                          has_reduced_footfall=True).root_container.contents[0]
    views = [(type(v).__name__, v.name) for v in left.contents]
    assert views == [("Spatial3DView", "body"), ("StateTimelineView", "gait diagram: foot contacts"),
                     ("StateTimelineView", "gait diagram: CPG phases"),
                     ("StateTimelineView", "gait diagram: reduced model")]
    # without phases there is nothing to draw the intent from
    left = make_blueprint(["theta", "g_x"]).root_container.contents[0]
    assert [v.name for v in left.contents] == ["body", "gait diagram: foot contacts"]


def _xyzw(mat9: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, mat9)
    return np.r_[q[1:], q[0]] * (1 if q[0] >= 0 else -1)


def _canon(q_xyzw: np.ndarray) -> np.ndarray:
    return q_xyzw * (1 if q_xyzw[3] >= 0 else -1)  # q and -q are one rotation


def test_geoms_are_placed_where_mujoco_puts_them(model, tmp_path):
    # Slow, obvious reference: mj_forward on each row and MuJoCo's own geom_xpos / geom_xmat.
    times, qpos, (xpos, xquat), series, footfall = _episode(model, steps=30)
    out = tmp_path / "ep.rrd"
    write_recording(out, model, times, None, series, footfall, LEGS, body_pose=(xpos, xquat),
                    scene_fps=None)
    ch = _chunks(out)
    gid = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i): i for i in range(model.ngeom)}
    box_c = _column(ch["/scene/boxes"], "Boxes3D:centers")
    box_q = _column(ch["/scene/boxes"], "Boxes3D:quaternions")
    ell_c = _column(ch["/scene/ellipsoids"], "Ellipsoids3D:centers")
    cap_t = _column(ch["/scene/capsules"], "Capsules3D:translations")
    cap_q = _column(ch["/scene/capsules"], "Capsules3D:quaternions")
    cyl_c = _column(ch["/scene/cylinders"], "Cylinders3D:centers")
    mesh_t = _column(ch["/scene/meshes/tet"], "Transform3D:translation")
    mesh_q = _column(ch["/scene/meshes/tet"], "Transform3D:quaternion")
    data = mujoco.MjData(model)
    for k in (0, 13, 29):
        data.qpos[:] = qpos[k]
        mujoco.mj_forward(model, data)
        gx, gm = data.geom_xpos, data.geom_xmat
        np.testing.assert_allclose(box_c[k], gx[gid["box"]], atol=1e-5)
        np.testing.assert_allclose(_canon(np.array(box_q[k])), _xyzw(gm[gid["box"]]), atol=1e-5)
        np.testing.assert_allclose(np.array(ell_c[k]), gx[[gid["ball"], gid["egg"]]], atol=1e-5)
        np.testing.assert_allclose(cyl_c[k], gx[gid["can"]], atol=1e-5)
        # the capsule spans MuJoCo's segment: from its translation, length 0.2 along its own z
        z = gm[gid["shin"]].reshape(3, 3)[:, 2]
        ends = {tuple(np.round(gx[gid["shin"]] + s * 0.1 * z, 5)) for s in (-1, 1)}
        q = np.array(cap_q[k])
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, np.r_[q[3], q[:3]])
        start = np.array(cap_t[k])
        got = {tuple(np.round(start, 5)), tuple(np.round(start + rot.reshape(3, 3)[:, 2] * 0.2, 5))}
        assert got == ends
        np.testing.assert_allclose(mesh_t[k], gx[gid["tet"]], atol=1e-5)
        np.testing.assert_allclose(_canon(np.array(mesh_q[k])), _xyzw(gm[gid["tet"]]), atol=1e-5)
    # static sizes: box half sizes, the sphere as an ellipsoid of equal half sizes, the plane as
    # a thin box whose top face is the plane
    assert np.allclose(_static(ch["/scene/boxes"], "Boxes3D:half_sizes"), [[.1, .05, .02]])
    assert np.allclose(_static(ch["/scene/ellipsoids"], "Ellipsoids3D:half_sizes"),
                       [[.03, .03, .03], [.03, .02, .01]])
    floor_c = _static(ch["/scene/world/boxes"], "Boxes3D:centers")
    floor_h = _static(ch["/scene/world/boxes"], "Boxes3D:half_sizes")
    assert np.isclose(floor_c[0][2] + floor_h[0][2], 0.0) and np.allclose(floor_h[0][:2], [3, 3])


def test_body_pose_and_qpos_give_the_same_scene(model, tmp_path):
    times, qpos, (xpos, xquat), series, footfall = _episode(model, steps=50)
    a, b = tmp_path / "a.rrd", tmp_path / "b.rrd"
    write_recording(a, model, times, None, series, footfall, LEGS, body_pose=(xpos, xquat))
    write_recording(b, model, times, qpos, series, footfall, LEGS)
    ca = np.array(_column(_chunks(a)["/scene/capsules"], "Capsules3D:translations"))
    cb = np.array(_column(_chunks(b)["/scene/capsules"], "Capsules3D:translations"))
    np.testing.assert_allclose(ca, cb, atol=1e-9)


def test_scene_is_decimated_to_scene_fps_and_series_are_not(model, tmp_path):
    times, qpos, _, series, footfall = _episode(model, steps=200)  # 500 rows per second
    out = tmp_path / "ep.rrd"
    write_recording(out, model, times, qpos, series, footfall, LEGS, scene_fps=50.0)
    ch = _chunks(out)
    assert _rows(ch["/scene/boxes"]) == len(range(0, 200, 10))  # every 10th row: 50 Hz
    assert _rows(ch["/series/g_x"]) == 200
    t_scene = np.array(_column(ch["/scene/boxes"], "sim_time"), dtype="timedelta64[ns]")
    np.testing.assert_allclose(t_scene.astype(np.int64) * 1e-9, times[::10], atol=1e-9)
    with pytest.raises(GaitshiftError, match="scene_fps"):
        write_recording(tmp_path / "y.rrd", model, times, qpos, series, scene_fps=0.0)


def test_camera_frames_are_logged_as_jpeg(model, tmp_path):
    times, qpos, _, series, _ = _episode(model, steps=20)
    frames = [np.full((16, 24, 3), k * 10, np.uint8) for k in range(5)]
    out = tmp_path / "cam.rrd"
    write_recording(out, model, times, None, {"g_x": series["g_x"]},
                    frames=(times[::4][:5], frames))
    ch = _chunks(out)
    assert _rows(ch["/camera/image"]) == 5
    media = _column(ch["/camera/image"], "EncodedImage:media_type")
    assert media == ["image/jpeg"] * 5
    assert not any(p.startswith("/scene") for p in ch)  # no qpos, no body_pose: no 3-D scene


def test_bad_input_raises_and_leaves_no_file(model, tmp_path):
    times, qpos, _, series, footfall = _episode(model, steps=20)
    with pytest.raises(GaitshiftError, match=r"series 'g_x' has shape \(19,\)"):
        write_recording(tmp_path / "x.rrd", model, times, qpos, {"g_x": series["g_x"][:-1]})
    with pytest.raises(GaitshiftError, match="qpos has shape"):
        write_recording(tmp_path / "x.rrd", model, times, qpos[:, :3], series)
    with pytest.raises(GaitshiftError, match="footfall has shape"):
        write_recording(tmp_path / "x.rrd", model, times, qpos, series, footfall[:, :1], LEGS)
    with pytest.raises(GaitshiftError, match="unsupported suffix"):
        write_recording(tmp_path / "x.mp4", model, times, qpos, series)
    with pytest.raises(GaitshiftError, match="does not exist"):
        write_recording(tmp_path / "nope" / "x.rrd", model, times, qpos, series)
    assert list(tmp_path.iterdir()) == []


def test_logging_is_batched_not_one_call_per_scalar(model, tmp_path, monkeypatch):
    times, qpos, _, series, footfall = _episode(model, steps=100)
    calls = {"log": 0, "send_columns": 0}
    for name in calls:
        original = getattr(rr.RecordingStream, name)

        def counting(self, *a, _orig=original, _name=name, **k):
            calls[_name] += 1
            return _orig(self, *a, **k)

        monkeypatch.setattr(rr.RecordingStream, name, counting)
    write_recording(tmp_path / "x.rrd", model, times, qpos, series, footfall, LEGS)
    n_entities = len(series) + 2 * len(LEGS) + 5  # series, footfall (contacts, CPG) legs, 4 moving shapes + 1 mesh
    assert calls["send_columns"] == n_entities  # one per entity for the whole episode
    assert calls["log"] < 3 * (model.ngeom + len(series))  # static things only, not per step
    assert recording.TIMELINE == "sim_time"


def test_unwritable_folder_is_one_line_error(model, tmp_path):
    import os
    import tempfile

    times, qpos, _, series, _ = _episode(model, steps=5)
    if os.geteuid() != 0:
        folder = tmp_path / "ro"
        folder.mkdir()
        folder.chmod(0o500)
    else:
        folder = Path("/sys")  # sysfs refuses new files even to root
        try:
            fd, name = tempfile.mkstemp(dir=folder)
        except OSError:
            pass
        else:
            os.close(fd)
            os.unlink(name)
            pytest.skip("no unwritable folder available to root here")
    with pytest.raises(GaitshiftError, match="cannot write in") as info:
        write_recording(folder / "x.rrd", model, times, qpos, series)
    assert "\n" not in str(info.value)


def test_a_recording_carries_what_made_it_and_labels_whose_series_is_whose(model, tmp_path):
    """The "gaitshift" recording property holds the config, versions and seed (a recording is often
    moved away from its run's folder); the reduced model's lines are labelled as the reduced model's
    where they share a plot with the body's; the unwrapped phase angle has a plot of its own."""
    times, qpos, _, series, footfall = _episode(model)
    out = tmp_path / "ep.rrd"
    write_recording(out, model, times, qpos, series, footfall, LEGS, reduced={"theta": series["theta"]},
                    properties={"config": '{"omega": 1.5}', "versions": '{"gaitshift": "x"}', "seed": 7})
    ch = _chunks(out)
    rb = ch["/__properties/gaitshift"][0].to_record_batch()
    got = {n: rb.column(n).to_pylist()[0] for n in ("config", "versions", "seed")}
    assert got == {"config": ['{"omega": 1.5}'], "versions": ['{"gaitshift": "x"}'], "seed": [7]}
    assert _static(ch["/reduced/theta"], "SeriesLines:names") == ["reduced theta L", "reduced theta R"]
    assert _static(ch["/series/theta"], "SeriesLines:names") == ["theta L", "theta R"]
    groups = recording.group_series(["theta", "sin_theta", "g_x"])
    assert groups["phase angle θ (rad, unwrapped)"] == ["theta"] and groups["phases"] == ["sin_theta"]
