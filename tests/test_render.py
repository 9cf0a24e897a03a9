"""Off-screen rendering on the CPU (Mesa EGL): frames are real images, move with the body, and bad
sizes, cameras and backends give one-line GaitshiftErrors."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import pytest

from gaitshift.errors import GaitshiftError
from gaitshift.output import egl
from gaitshift.output.render import OffscreenRenderer, render_frames, sample_indices

W, H = 96, 64

@pytest.fixture(scope="module")
def model(box_xml: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(box_xml)


def _red(frame: np.ndarray) -> np.ndarray:
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    return (r > 90) & (r > 2 * g) & (r > 2 * b)


def _qpos(model: mujoco.MjModel, x: float = 0.0, hinge: float = 0.0) -> np.ndarray:
    q = model.qpos0.copy()
    q[0] = x
    q[7] = hinge
    return q


def test_frame_is_an_image_and_not_blank(model):
    with OffscreenRenderer(model, width=W, height=H, camera="fixed", shadows=False) as r:
        frame = r.render_qpos(_qpos(model))
    assert frame.shape == (H, W, 3) and frame.dtype == np.uint8
    assert frame.std() > 10.0  # a blank (one-colour) frame has std 0
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 20
    # the red box is in view: some pixels are clearly red
    assert _red(frame).sum() > 20


def test_frames_change_as_the_body_moves(model):
    with OffscreenRenderer(model, width=W, height=H, camera="fixed", shadows=False) as r:
        a = r.render_qpos(_qpos(model, x=0.0)).astype(int)
        a2 = r.render_qpos(_qpos(model, x=0.0)).astype(int)
        b = r.render_qpos(_qpos(model, x=0.4)).astype(int)
        c = r.render_qpos(_qpos(model, hinge=1.2)).astype(int)
    np.testing.assert_array_equal(a, a2)  # same state, same pixels
    assert np.abs(a - b).mean() > 1.0
    assert np.abs(a - c).mean() > 0.2


def test_tracking_camera_follows_the_body(model):
    # A camera tracking the box keeps it in the same place while a fixed one sees it move.
    with OffscreenRenderer(model, width=W, height=H, track_body="box", shadows=False) as r:
        a = r.render_qpos(_qpos(model, x=0.0))
        b = r.render_qpos(_qpos(model, x=0.5))
    red_a, red_b = _red(a), _red(b)
    assert red_a.sum() > 20 and red_b.sum() > 20
    centre_a = np.argwhere(red_a).mean(axis=0)
    centre_b = np.argwhere(red_b).mean(axis=0)
    assert np.abs(centre_a - centre_b).max() < 3.0


def test_render_frames_iterates_a_saved_trajectory(model):
    qpos = np.stack([_qpos(model, x=x) for x in np.linspace(0, 0.4, 5)])
    frames = list(render_frames(model, qpos, width=W, height=H, camera="fixed", every=2,
                                shadows=False))
    assert len(frames) == 3
    assert all(f.shape == (H, W, 3) for f in frames)
    assert np.abs(frames[0].astype(int) - frames[2].astype(int)).mean() > 1.0


def test_frame_larger_than_framebuffer_names_the_xml_fix(model):
    with pytest.raises(GaitshiftError, match=r'offwidth="1280" offheight="720"') as info:
        OffscreenRenderer(model, width=1280, height=720)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("size", [(0, 10), (10, -1), (10.5, 10)])
def test_bad_frame_size(model, size):
    with pytest.raises(GaitshiftError, match="positive integers"):
        OffscreenRenderer(model, width=size[0], height=size[1])


def test_unknown_camera_and_body_list_the_valid_names(model):
    with pytest.raises(GaitshiftError, match="fixed"):
        OffscreenRenderer(model, width=W, height=H, camera="nope")
    with pytest.raises(GaitshiftError, match="box, arm"):
        OffscreenRenderer(model, width=W, height=H, track_body="nope")


def test_render_qpos_checks_the_shape(model):
    with OffscreenRenderer(model, width=W, height=H, shadows=False) as r:
        with pytest.raises(GaitshiftError, match=r"\(8,\)"):
            r.render_qpos(np.zeros(3))
    with pytest.raises(GaitshiftError, match="closed"):
        r.render_qpos(_qpos(model))


def _slow_sample_indices(times, fps):
    out, k = [], 0
    while times[0] + k / fps <= times[-1] + 1e-9:
        t = times[0] + k / fps
        out.append(min(i for i in range(len(times)) if times[i] >= t - 1e-12))
        k += 1
    return np.array(out)


@pytest.mark.parametrize("dt,fps", [(0.002, 30.0), (0.005, 24.0), (0.05, 60.0)])
def test_sample_indices_matches_a_loop(dt, fps):
    times = np.arange(0, 501) * dt * 0.5 + 0.1
    np.testing.assert_array_equal(sample_indices(times, fps), _slow_sample_indices(times, fps))


@pytest.mark.parametrize("fps", [0.0, -5.0, float("nan")])
def test_sample_indices_rejects_bad_fps(fps):
    with pytest.raises(GaitshiftError, match="fps"):
        sample_indices(np.linspace(0, 1, 11), fps)


def _run(code: str, env_gl: str | None, *args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, MUJOCO_GL=env_gl)
    if env_gl is None:
        del env["MUJOCO_GL"]
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args], env=env,
                          capture_output=True, text=True, timeout=60)


def test_user_set_mujoco_gl_is_respected():
    # gaitshift must not overwrite MUJOCO_GL; mujoco is imported only if the backend can load.
    out = _run("""
        import os, gaitshift
        from gaitshift.errors import GaitshiftError
        from gaitshift.output import egl
        print(os.environ["MUJOCO_GL"])
        try:
            egl.check_backend()
        except GaitshiftError as e:
            print("ERR", e)
        else:
            from mujoco.rendering.classic import gl_context
            print(gl_context.GLContext.__module__)
    """, "osmesa")
    lines = out.stdout.splitlines()
    assert out.returncode == 0, out.stderr
    assert lines[0] == "osmesa"
    assert lines[1].startswith("ERR MUJOCO_GL='osmesa'") or lines[1] == "mujoco.osmesa"


def test_import_changes_nothing_and_egl_is_chosen_when_a_renderer_is_made(box_xml):
    """`import gaitshift` (and its figures) sets no variable, loads no GL and picks no matplotlib
    backend; with MUJOCO_GL unset, the first renderer uses EGL (this machine has libEGL)."""
    out = _run("""
        import os, sys
        before = dict(os.environ)
        import gaitshift, gaitshift.output.figures, gaitshift.experiments.episode
        print(dict(os.environ) == before, "matplotlib.pyplot" in sys.modules, "OpenGL" in sys.modules)
        import mujoco
        from gaitshift.output.render import OffscreenRenderer
        m = mujoco.MjModel.from_xml_string(sys.argv[1])
        with OffscreenRenderer(m, width=32, height=32, camera="fixed") as r:
            frame = r.render_qpos(m.qpos0)
        from mujoco.rendering.classic import gl_context
        print(gl_context.GLContext.__module__, frame.shape, int(frame.max()) > 0)
    """, None, box_xml)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "True False False"
    assert lines[1] == "mujoco.egl (32, 32, 3) True"


def test_disabled_backend_gives_one_line_install_hint(box_xml):
    out = _run("""
        import sys, gaitshift, mujoco
        from gaitshift.errors import GaitshiftError
        from gaitshift.output.render import OffscreenRenderer
        m = mujoco.MjModel.from_xml_string(sys.argv[1])
        try:
            OffscreenRenderer(m, width=32, height=32)
        except GaitshiftError as e:
            print(e)
    """, "disable", box_xml)
    assert out.returncode == 0, out.stderr
    msg = out.stdout.strip()
    assert "\n" not in msg
    for pkg in egl.EGL_PACKAGES:
        assert pkg in msg
    assert "MUJOCO_GL=osmesa" in msg


def _libegl_path() -> str | None:
    try:
        out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, timeout=10).stdout
    except OSError:
        return None
    for line in out.splitlines():
        if line.strip().startswith("libEGL.so.1 "):
            return line.split("=>")[-1].strip()
    return None


def test_without_libegl_the_default_backend_is_disable():
    # Hide libEGL in a private mount namespace (needs root and unshare, as in the dev container).
    lib = _libegl_path()
    if shutil.which("unshare") is None or lib is None or os.geteuid() != 0:
        pytest.skip("needs root, unshare and a system libEGL")
    code = "from gaitshift.output import egl; print(egl.default_gl_backend())"
    script = f"mount --bind /dev/null {lib} && {sys.executable} -c '{code}'"
    out = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True,
                         timeout=60)
    if out.returncode != 0 and "mount" in out.stderr:
        pytest.skip(f"cannot make a mount namespace here: {out.stderr.strip()}")
    assert out.stdout.strip() == "disable", out.stderr
    assert egl.default_gl_backend() == "egl"  # and this machine does have EGL


def test_second_attempt_after_a_context_failure_is_refused(monkeypatch):
    monkeypatch.setattr(egl, "_context_failure", None)
    err = egl.note_context_failure(RuntimeError("eglInitialize failed"))
    assert "eglInitialize failed" in str(err) and "libegl1" in str(err)
    with pytest.raises(GaitshiftError, match="already failed once"):
        egl.check_backend()


@pytest.mark.parametrize("name", ["quadruped", "biped"])
def test_packaged_models_allow_1280x720_and_have_a_tracking_camera(name):
    from gaitshift.models.names import model_path
    from gaitshift.output.render import check_frame_size

    path = model_path(name)

    model = mujoco.MjModel.from_xml_path(str(path))
    check_frame_size(model, 1280, 720)  # raises if the framebuffer is smaller
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track") >= 0
