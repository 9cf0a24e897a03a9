"""Videos (MP4 through an ffmpeg pipe, GIF for small previews) with encoding off the render thread.

``VideoWriter`` hands frames to a background thread that feeds ffmpeg (imageio-ffmpeg's pipe) or
collects GIF frames, so rendering or simulating overlaps with encoding. It writes to a temporary
name in the destination folder and renames on success, so a failed or interrupted run leaves no
partial file. ``write_video`` re-renders a saved trajectory sampled at the video's frame rate;
``FrameClock`` does the same sampling live, inside a simulation loop::

    clock = FrameClock(fps)
    with OffscreenRenderer(model, width=w, height=h) as r, VideoWriter(path, fps=fps,
            width=w, height=h) as video:
        while ...:
            mujoco.mj_step(model, data)
            if clock.due(data.time):
                video.write(r.render(data))
"""
from __future__ import annotations

import os
import queue
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType

import imageio.v3 as iio
import imageio_ffmpeg
import mujoco
import numpy as np

from gaitshift.errors import GaitshiftError
from gaitshift.output.files import temporary_sibling
from gaitshift.output.render import (
    OffscreenRenderer,
    check_fps,
    check_frame_size,
    check_trajectory,
    sample_indices,
)

SUFFIXES = (".mp4", ".gif")
MIN_FPS = 1.0
"""Below one frame per second ffmpeg writes an MP4 that players cannot open (a 261-byte file)."""
_STOP = object()


def prepare_output(path: str | os.PathLike[str], suffixes: Sequence[str]) -> tuple[Path, Path]:
    """Check that ``path`` can be written and create its temporary sibling (returned second).

    Raises :class:`GaitshiftError` for a wrong suffix, a missing or unwritable folder.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in suffixes:
        raise GaitshiftError(f"{path}: unsupported suffix {suffix!r}; use one of {', '.join(suffixes)}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise GaitshiftError(f"{path}: folder {folder} does not exist; create it first")
    if path.is_dir():
        raise GaitshiftError(f"{path} is a folder; give a file name ending in {suffix}")
    try:
        tmp = temporary_sibling(path)  # also removes temporaries a killed run left here
    except GaitshiftError:
        reason = "not writable" if not os.access(folder, os.W_OK) else "cannot create a file"
        raise GaitshiftError(f"{path}: cannot write in {folder} ({reason}); choose a writable folder") from None
    return path, tmp


def check_video_size(path: str | os.PathLike[str], width: int, height: int) -> None:
    """MP4 (H.264, yuv420p) needs an even width and height: checked before any work."""
    if Path(path).suffix.lower() == ".mp4" and (int(width) % 2 or int(height) % 2):
        raise GaitshiftError(
            f"MP4 (H.264, yuv420p) needs an even width and height, got {width}x{height}; "
            f"use --width {int(width) + int(width) % 2} --height {int(height) + int(height) % 2}"
        )


def finish_output(tmp: Path, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise GaitshiftError(f"{path}: cannot write ({exc.strerror}); choose another path") from exc


class VideoWriter:
    """Write (height, width, 3) uint8 frames to ``path`` (.mp4 or .gif); a context manager.

    On a clean exit the file appears under its final name; on an exception (or :meth:`abort`) the
    temporary file is removed. ``comment`` goes into the file's metadata (the MP4's comment tag, the
    GIF's comment block): what produced it. ``quality`` is imageio-ffmpeg's 0-10 scale and ``preset`` x264's
    speed preset (MP4 only): "ultrafast" costs ~3.7 ms of CPU per 640x480 frame here against ~7 for
    "veryfast" and ~50 for x264's default "medium" (files ~1.5x larger than "veryfast"), which
    matters when the encoder shares the cores with a software (llvmpipe) renderer. GIF frames
    are kept in memory until close (previews only), and Pillow merges identical consecutive GIF
    frames into one longer frame.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        fps: float,
        width: int,
        height: int,
        quality: float = 7.0,
        preset: str = "ultrafast",
        max_queued: int = 16,
        comment: str | None = None,
    ) -> None:
        self.fps = check_fps(fps)
        self._comment = comment
        if int(width) != width or int(height) != height or width <= 0 or height <= 0:
            raise GaitshiftError(f"video size must be positive integers, got {width}x{height}")
        self.width, self.height = int(width), int(height)
        suffix = Path(path).suffix.lower()
        check_video_size(path, self.width, self.height)
        if self.fps < MIN_FPS:
            raise GaitshiftError(f"fps {fps:g} is below {MIN_FPS:g}: players cannot show such a video; use fps >= {MIN_FPS:g}")
        self.path, self._tmp = prepare_output(path, SUFFIXES)
        self._suffix = suffix
        self._quality = float(quality)
        self._preset = preset
        self._queue: queue.Queue[object] = queue.Queue(maxsize=max_queued)
        self._error: BaseException | None = None
        self._abort = False
        self._closed = False
        self._saved = False
        self.frames_written = 0
        self._thread = threading.Thread(target=self._work, name=f"video:{self.path.name}", daemon=True)
        self._thread.start()

    # -- worker ---------------------------------------------------------------------------------
    def _frames(self):
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            if self._error is None and not self._abort:
                yield item

    def _work(self) -> None:
        try:
            if self._suffix == ".mp4":
                self._work_mp4()
            else:
                self._work_gif()
        except BaseException as exc:  # reported by write()/close() on the caller's thread
            self._error = exc
            for _ in self._frames():  # drain so the producer never blocks on a full queue
                pass

    def _work_mp4(self) -> None:
        gen = imageio_ffmpeg.write_frames(
            str(self._tmp), (self.width, self.height), fps=self.fps, codec="libx264",
            quality=self._quality, macro_block_size=2, ffmpeg_log_level="error",
            output_params=["-preset", self._preset]
            + (["-metadata", f"comment={self._comment}"] if self._comment else []),
        )
        gen.send(None)  # start ffmpeg
        try:
            for frame in self._frames():
                gen.send(frame)
                self.frames_written += 1
        finally:
            gen.close()

    def _work_gif(self) -> None:
        frames = list(self._frames())
        self.frames_written = len(frames)
        if frames and not self._abort:
            iio.imwrite(self._tmp, np.stack(frames), extension=".gif",
                        duration=1000.0 / self.fps, loop=0,
                        **({"comment": self._comment.encode()} if self._comment else {}))

    # -- caller ---------------------------------------------------------------------------------
    def _raise_worker_error(self) -> None:
        if self._error is not None:
            raise GaitshiftError(
                f"{self.path}: encoding failed ({type(self._error).__name__}: {self._error})"
            ) from self._error

    def write(self, frame: np.ndarray) -> None:
        """Queue one frame; blocks only when the encoder is ``max_queued`` frames behind."""
        if self._closed:
            raise GaitshiftError(f"{self.path}: the video writer is closed")
        self._raise_worker_error()
        frame = np.asarray(frame)
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise GaitshiftError(
                f"frame has shape {frame.shape} and dtype {frame.dtype}; "
                f"expected ({self.height}, {self.width}, 3) uint8"
            )
        self._queue.put(np.ascontiguousarray(frame))

    def _stop(self) -> None:
        if not self._closed:
            self._closed = True
            self._queue.put(_STOP)
            self._thread.join()

    def close(self) -> Path:
        """Finish encoding and move the file to its final name; returns that path."""
        if self._closed:
            if not self._saved:
                raise GaitshiftError(f"{self.path}: the writer was aborted; nothing saved")
            return self.path
        self._stop()
        if self._error is not None or self.frames_written == 0:
            self._tmp.unlink(missing_ok=True)
            self._raise_worker_error()
            raise GaitshiftError(f"{self.path}: no frames were written; nothing saved")
        finish_output(self._tmp, self.path)
        self._saved = True
        return self.path

    def abort(self) -> None:
        """Stop without saving; the temporary file is removed."""
        self._abort = True
        self._stop()
        self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


class FrameClock:
    """Decides, from simulation time, when a video frame is due: frames at t0 + k/fps, each
    taken at the first step at or after its time (as :func:`render.sample_indices` does). Frames
    that one long step jumps over are merged into one."""

    def __init__(self, fps: float, t0: float = 0.0) -> None:
        self.fps = check_fps(fps)
        self.t0 = float(t0)
        self._k = 0

    def due(self, t: float) -> bool:
        tol = 1e-9 / self.fps
        if t < self.t0 + self._k / self.fps - tol:
            return False
        self._k = int(np.floor((t - self.t0 + tol) * self.fps)) + 1
        return True


def _overlay_grid(n_legs: int) -> tuple[int, int]:
    # LF, RF, LH, RH -> 2x2 seen from above with the nose up; L, R -> 1x2; otherwise one row.
    return (2, 2) if n_legs == 4 else (1, n_legs)


def draw_stance_overlay(
    frame: np.ndarray,
    stance: np.ndarray,
    *,
    box: int | None = None,
    margin: int = 8,
    top: int | None = None,
    stance_rgb: tuple[int, int, int] = (40, 210, 90),
    swing_rgb: tuple[int, int, int] = (45, 45, 50),
) -> np.ndarray:
    """Draw one small box per leg in the frame's top-left corner, in place: filled ``stance_rgb``
    for stance, ``swing_rgb`` with a ``stance_rgb`` border for swing. Four legs in the order
    LF, RF, LH, RH are drawn 2x2 as seen from above (fore row on top); ``top`` (default
    ``margin``) is the first row's offset, below a caption. Returns ``frame``."""
    stance = np.asarray(stance, dtype=bool).ravel()
    rows, cols = _overlay_grid(stance.size)
    h, w = frame.shape[:2]
    size = max(6, h // 24) if box is None else int(box)
    gap = max(2, size // 4)
    top = margin if top is None else int(top)
    if margin + cols * (size + gap) > w or top + rows * (size + gap) > h:
        return frame  # too small a frame to draw on
    on = np.array(stance_rgb, dtype=np.uint8)
    off = np.array(swing_rgb, dtype=np.uint8)
    edge = max(1, size // 6)
    for k, down in enumerate(stance):
        r, c = divmod(k, cols)
        y0, x0 = top + r * (size + gap), margin + c * (size + gap)
        cell = frame[y0:y0 + size, x0:x0 + size]
        cell[...] = on
        if not down:
            cell[edge:-edge, edge:-edge] = off
    return frame


def caption_at(captions: Sequence[tuple[float, str]], t: float) -> str:
    """The text of the latest caption that has started at time t ('' before the first)."""
    text = ""
    for start, label in captions:
        if start <= t + 1e-9:
            text = label
    return text


CAPTION_BAND = 28
"""Pixels at the frame's top that a caption's band may cover: the stance boxes start below it."""


def draw_caption(frame: np.ndarray, text: str) -> None:
    """Write ``text`` in white on a dark band at the frame's top-left (within ``CAPTION_BAND``
    rows), in place (Pillow, which imageio already needs)."""
    if not text:
        return
    from PIL import Image, ImageDraw
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    box = draw.textbbox((8, 6), text)
    draw.rectangle((box[0] - 4, box[1] - 3, box[2] + 4, box[3] + 3), fill=(0, 0, 0))
    draw.text((8, 6), text, fill=(255, 255, 255))
    frame[...] = np.asarray(img)


def decorate_frame(frame: np.ndarray, stance: np.ndarray | None, caption: str | None) -> None:
    """The overlays ``write_video`` draws, in place: the stance boxes (below the caption's band in
    a video with captions: ``caption`` not None) and the caption's text."""
    if stance is not None:
        draw_stance_overlay(frame, stance, top=CAPTION_BAND if caption is not None else None)
    if caption:
        draw_caption(frame, caption)


def write_video(
    path: str | os.PathLike[str],
    model: mujoco.MjModel,
    times: np.ndarray,
    qpos: np.ndarray,
    *,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    camera: str | int | None = None,
    track_body: str | int | None = None,
    footfall: np.ndarray | None = None,
    leg_names: Sequence[str] | None = None,
    shadows: bool | None = None,
    quality: float = 7.0,
    preset: str = "ultrafast",
    on_frame: Callable[[float, np.ndarray], None] | None = None,
    captions: Sequence[tuple[float, str]] | None = None,
    comment: str | None = None,
) -> int:
    """Render the trajectory ``qpos`` (T, nq) at ``times`` (T,) seconds into ``path`` (.mp4/.gif),
    sampled at ``fps`` frames per simulated second (real-time playback). ``footfall`` (T, n_legs)
    bool (True = stance) adds the stance/swing overlay. ``captions`` [(t_start, text), ...] writes
    the latest caption that has started in the frame's top-left corner (a ramp's ω and gait).
    ``on_frame(t, frame)`` sees each frame (e.g. to keep JPEGs for a recording:
    ``recording.encode_jpeg``); ``comment`` is written into the file's metadata. Returns the frame count."""
    times = np.asarray(times, dtype=np.float64)
    qpos = np.asarray(qpos, dtype=np.float64)
    check_trajectory(model, times, qpos)
    check_fps(fps)
    check_frame_size(model, width, height)
    if footfall is not None:
        footfall = np.asarray(footfall, dtype=bool)
        if footfall.ndim != 2 or footfall.shape[0] != qpos.shape[0]:
            raise GaitshiftError(f"footfall has shape {footfall.shape}, expected ({qpos.shape[0]}, n_legs)")
        if leg_names is not None and len(leg_names) != footfall.shape[1]:
            raise GaitshiftError(f"{len(leg_names)} leg names for {footfall.shape[1]} footfall columns")
    indices = sample_indices(times, fps)
    # The writer first: a bad output path fails before a GL context is made.
    with VideoWriter(path, fps=fps, width=width, height=height, quality=quality,
                     preset=preset, comment=comment) as video, \
            OffscreenRenderer(model, width=width, height=height, camera=camera,
                              track_body=track_body, shadows=shadows) as renderer:
        for i in indices:
            frame = renderer.render_qpos(qpos[i])
            decorate_frame(frame, None if footfall is None else footfall[i],
                           caption_at(captions, float(times[i])) if captions else None)
            video.write(frame)
            if on_frame is not None:
                on_frame(float(times[i]), frame)
    return int(indices.size)
