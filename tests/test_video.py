"""Videos: MP4/GIF read back with the expected frame count and size; bad input leaves no file."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import imageio.v2 as iio2
import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from gaitshift.errors import GaitshiftError
from gaitshift.output.render import sample_indices
from gaitshift.output.video import FrameClock, VideoWriter, draw_stance_overlay, write_video

W, H = 64, 48


@pytest.fixture(scope="module")
def model(box_xml: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(box_xml)


def _trajectory(model: mujoco.MjModel, duration: float = 1.0, dt: float = 0.01):
    times = np.arange(0.0, duration + 1e-9, dt)
    qpos = np.tile(model.qpos0, (times.size, 1))
    qpos[:, 0] = 0.4 * np.sin(2 * np.pi * times)  # slide the box along x
    return times, qpos


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".partial" in p.name)


def test_mp4_reads_back_with_expected_count_and_size(model, tmp_path):
    times, qpos = _trajectory(model)
    footfall = np.stack([np.sin(2 * np.pi * times) > 0] * 4, axis=1)
    out = tmp_path / "ep.mp4"
    seen: list[float] = []
    n = write_video(out, model, times, qpos, fps=20, width=W, height=H, camera="fixed",
                    footfall=footfall, leg_names=["LF", "RF", "LH", "RH"], shadows=False,
                    on_frame=lambda t, frame: seen.append(t))
    assert n == 21 == sample_indices(times, 20).size  # t = 0, 0.05, ..., 1.0
    np.testing.assert_allclose(seen, np.arange(21) * 0.05, atol=1e-9)
    reader = iio2.get_reader(out)
    try:
        assert reader.get_meta_data()["fps"] == pytest.approx(20.0)
        frames = [f for f in reader]
    finally:
        reader.close()
    assert len(frames) == 21
    assert frames[0].shape == (H, W, 3)
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask  # an ordinary file, not mkstemp's 0600
    # the box moves, so frames differ; the first and the half-period frame show it at x = 0
    assert np.abs(frames[5].astype(int) - frames[0].astype(int)).mean() > 1.0
    assert _leftovers(tmp_path) == []


def test_gif_preview(model, tmp_path):
    times, qpos = _trajectory(model, duration=0.5)
    qpos[:, 0] = 0.8 * times  # monotone: Pillow merges identical consecutive GIF frames
    out = tmp_path / "preview.gif"
    n = write_video(out, model, times, qpos, fps=10, width=W, height=H, camera="fixed",
                    shadows=False)
    frames = iio.imread(out)
    assert n == 6 and frames.shape[:3] == (6, H, W)


def test_overlay_draws_stance_filled_and_swing_hollow():
    frame = np.zeros((48, 64, 3), np.uint8)
    draw_stance_overlay(frame, np.array([True, False, False, True]), box=8, margin=2)
    on, off = np.array([40, 210, 90]), np.array([45, 45, 50])
    gap = 2
    lf, rf = frame[2:10, 2:10], frame[2:10, 12:20]  # top row: LF, RF
    lh, rh = frame[12:20, 2:10], frame[12:20, 12:20]  # bottom row: LH, RH
    assert (lf == on).all() and (rh == on).all()
    assert (rf[4, 4] == off).all() and (rf[0, 0] == on).all() and (lh[4, 4] == off).all()
    assert frame[:, 22 + gap:].max() == 0  # nothing drawn outside the overlay


def test_writer_is_fed_from_a_simulation_loop(model, tmp_path):
    # The live pattern: FrameClock picks the frames, the writer encodes on its own thread.
    from gaitshift.output.render import OffscreenRenderer

    data = mujoco.MjData(model)
    clock = FrameClock(25.0)
    out = tmp_path / "live.mp4"
    with OffscreenRenderer(model, width=W, height=H, camera="fixed", shadows=False) as r, \
            VideoWriter(out, fps=25, width=W, height=H) as video:
        for _ in range(110):  # 0.22 s at dt = 0.002: frames at t = 0, 0.04, ..., 0.20
            mujoco.mj_step(model, data)
            if clock.due(data.time):
                video.write(r.render(data))
    assert video.frames_written == 6
    assert sum(1 for _ in iio2.get_reader(out)) == 6


def test_exception_inside_the_writer_leaves_no_file(tmp_path):
    out = tmp_path / "broken.mp4"
    with pytest.raises(RuntimeError, match="boom"):
        with VideoWriter(out, fps=10, width=W, height=H) as video:
            video.write(np.zeros((H, W, 3), np.uint8))
            raise RuntimeError("boom")
    assert not out.exists() and _leftovers(tmp_path) == []


def test_wrong_frame_shape_is_refused(tmp_path):
    with pytest.raises(GaitshiftError, match=r"expected \(48, 64, 3\) uint8"):
        with VideoWriter(tmp_path / "x.mp4", fps=10, width=W, height=H) as video:
            video.write(np.zeros((H, W), np.uint8))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fps", [0, -1, float("inf")])
def test_bad_fps_is_refused_before_anything_is_written(model, tmp_path, fps):
    times, qpos = _trajectory(model, duration=0.1)
    with pytest.raises(GaitshiftError, match="fps must be a positive number"):
        write_video(tmp_path / "x.mp4", model, times, qpos, fps=fps, width=W, height=H)
    assert list(tmp_path.iterdir()) == []


def test_too_large_a_frame_names_the_xml_fix(model, tmp_path):
    times, qpos = _trajectory(model, duration=0.1)
    with pytest.raises(GaitshiftError, match='<visual><global offwidth="1280"'):
        write_video(tmp_path / "x.mp4", model, times, qpos, fps=10, width=1280, height=720)
    assert list(tmp_path.iterdir()) == []


def test_odd_mp4_size_and_unknown_suffix(tmp_path):
    with pytest.raises(GaitshiftError, match="even width and height"):
        VideoWriter(tmp_path / "x.mp4", fps=10, width=65, height=48)
    with pytest.raises(GaitshiftError, match=r"use one of \.mp4, \.gif"):
        VideoWriter(tmp_path / "x.avi", fps=10, width=64, height=48)
    assert list(tmp_path.iterdir()) == []


def _unwritable_dir(tmp_path: Path) -> Path:
    if os.geteuid() != 0:
        d = tmp_path / "ro"
        d.mkdir()
        d.chmod(0o500)
        return d
    sysfs = Path("/sys")  # sysfs refuses new files even to root
    if sysfs.is_dir():
        try:
            fd, name = tempfile.mkstemp(dir=sysfs)
        except OSError:
            return sysfs
        os.close(fd)
        os.unlink(name)
    pytest.skip("no unwritable folder available to root here")


def test_unwritable_and_missing_folders(tmp_path):
    with pytest.raises(GaitshiftError, match="cannot write in") as info:
        VideoWriter(_unwritable_dir(tmp_path) / "x.mp4", fps=10, width=W, height=H)
    assert "\n" not in str(info.value)
    with pytest.raises(GaitshiftError, match="does not exist"):
        VideoWriter(tmp_path / "missing" / "x.mp4", fps=10, width=W, height=H)


def test_frame_clock_matches_sample_indices():
    times = np.arange(0, 1001) * 0.002
    clock = FrameClock(30.0)
    due = [i for i, t in enumerate(times) if clock.due(t)]
    np.testing.assert_array_equal(due, sample_indices(times, 30.0))


def test_a_video_carries_what_made_it(tmp_path):
    """The comment goes into the MP4's metadata and the GIF's comment block."""
    import subprocess
    import imageio_ffmpeg
    from PIL import Image
    frame = np.zeros((16, 16, 3), np.uint8)
    for name in ("v.mp4", "v.gif"):
        with VideoWriter(tmp_path / name, fps=10, width=16, height=16, comment='{"seed": 3}') as video:
            video.write(frame)
            video.write(frame + 50)
    meta = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(tmp_path / "v.mp4"), "-f", "ffmetadata", "-"],
                          capture_output=True, text=True).stdout
    assert 'comment={"seed": 3}' in meta
    assert Image.open(tmp_path / "v.gif").info.get("comment") == b'{"seed": 3}'
