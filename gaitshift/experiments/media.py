"""Videos and rerun recordings of embodied episodes, fresh or re-rendered from a saved run folder.

Glue between an episode's trajectory (``episode.save`` layout: config.json, trajectory.npz) and the
output room (render, video, recording); simulation never imports this.
"""
from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..errors import GaitshiftError

SERIES = ("theta", "sin_theta", "model_loads", "foot_loads", "sole_height", "g_x", "g_y", "psi", "forward_speed",
          "omega_m")
"""Trajectory arrays logged as time series (per-leg arrays become one line per leg)."""


@dataclass(frozen=True)
class VideoOptions:
    fps: float = 30.0
    width: int = 640
    height: int = 480
    camera: str | None = None
    """A model camera; None = a free camera tracking the trunk."""
    overlay: bool = True
    """Draw each leg's stance (filled) / swing (empty) box into the frame."""
    shadows: bool = False
    """Off by default: ~5x faster under Mesa llvmpipe on a CPU."""


RUN_ORIGIN = ("versions", "omega_ramp", "body_sha256")
"""What a run's config.json holds beside its config that a rendered video or recording carries."""


def load_run(run_dir: str | os.PathLike, notes: list[str]
             ) -> tuple[dict[str, Any], dict[str, np.ndarray], dict[str, Any]]:
    """The saved config, trajectory and origin (its config.json's RUN_ORIGIN entries) of ``gaitshift
    run --out DIR``; a missing, broken or mismatched file is one GaitshiftError naming it. A body
    edited since the run is a note, added to ``notes`` (the caller prints it once every check has
    passed)."""
    import zipfile
    d = Path(run_dir)
    cfg_path, traj_path = d / "config.json", d / "trajectory.npz"
    if not d.is_dir():
        raise GaitshiftError(f"{d} is not a gaitshift run folder (no such folder); give the --out of a `gaitshift run`")
    for p in (cfg_path, traj_path):
        if not p.is_file():
            raise GaitshiftError(f"{d} is not a gaitshift run folder: {p.name} is missing")
    try:
        data = json.loads(cfg_path.read_text())
        config = data["config"]
        if not isinstance(config, dict):
            raise TypeError("config is not an object")
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as e:
        raise GaitshiftError(f"{cfg_path} is broken ({type(e).__name__}); rerun `gaitshift run` to rewrite it") from None
    from .episode import EpisodeConfig, body_change, located_config, make_config, stored_settings
    config = located_config(data, cfg_path)
    try:
        names = {f.name for f in dataclasses.fields(EpisodeConfig)}
        built = make_config(**stored_settings({k: v for k, v in config.items() if k in names}))
        change = body_change(data, built)
        if change:  # the trajectory's joint positions are drawn on today's file: say that it changed
            notes.append(f"note: {d} ran on another version of {built.model_file or 'the packaged body'} "
                         f"({change}): its recorded motion is drawn on the body as it is now")
    except GaitshiftError as e:
        raise GaitshiftError(f"{cfg_path} holds a config gaitshift cannot use: {e}") from None
    except TypeError as e:
        raise GaitshiftError(f"{cfg_path} is broken ({e})") from None
    try:
        with np.load(traj_path, allow_pickle=False) as z:
            traj = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as e:
        raise GaitshiftError(f"{traj_path} is broken ({type(e).__name__}); rerun `gaitshift run` to rewrite it") from None
    if "qpos" not in traj or "time" not in traj:
        raise GaitshiftError(f"{traj_path} holds no qpos/time (the run was saved without its trajectory)")
    t, q = np.asarray(traj["time"]), np.asarray(traj["qpos"])
    if t.ndim != 1 or t.size == 0 or q.ndim != 2 or q.shape[0] != t.size \
            or not np.issubdtype(t.dtype, np.number) or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise GaitshiftError(f"{traj_path} is broken (time {t.shape}, qpos {q.shape}); rerun `gaitshift run`")
    for k in SERIES + ("contact",):
        if k in traj and np.shape(traj[k])[:1] != (t.size,):
            raise GaitshiftError(f"{traj_path} is broken ({k} has shape {np.shape(traj[k])}, time {t.shape})")
    return config, traj, {k: data[k] for k in RUN_ORIGIN if data.get(k) is not None}


def _model_and_legs(config: Mapping[str, Any]):
    from ..models.body import load_model
    from ..models.names import SPECS, model_path
    spec = SPECS[config["model"]]
    path = config.get("model_file") or str(model_path(config["model"]))
    return load_model(path), spec


def _footfall(traj: Mapping[str, np.ndarray]) -> np.ndarray | None:
    return np.asarray(traj["contact"], dtype=bool) if "contact" in traj else None


def check_outputs(config: Mapping[str, Any], video: str | None, rrd: str | None,
                  opts: VideoOptions = VideoOptions()) -> None:
    """Fail before any simulation if a video or recording could not be written: suffix, folder
    (it must exist or be creatable; nothing is created here), a frame size the model's
    framebuffer cannot hold, an odd MP4 size, an unknown camera."""
    from ..output.files import check_file_target
    from ..output.render import check_frame_size, make_camera
    from ..output.video import SUFFIXES, check_video_size
    if video:
        check_file_target(video, SUFFIXES, "video")
    if rrd:
        check_file_target(rrd, (".rrd",), "recording")
    if video and rrd and Path(video).absolute() == Path(rrd).absolute():
        raise GaitshiftError("--video and --rrd name the same file")
    if video:
        model, _ = _model_and_legs(config)
        check_frame_size(model, opts.width, opts.height)
        check_video_size(video, opts.width, opts.height)
        if opts.camera is not None:
            make_camera(model, opts.camera)


def _folder_of(path: str | os.PathLike) -> None:
    from ..output.files import ensure_dir
    parent = Path(path).parent
    ensure_dir(parent if str(parent) else ".")


def video_frames(traj: Mapping[str, np.ndarray], fps: float) -> int:
    """How many frames ``write_episode_video`` renders (computed without allocating them)."""
    t = np.asarray(traj["time"], dtype=float)
    span = float(t[-1] - t[0]) if t.size else 0.0
    return int(np.floor(span * float(fps) + 1e-9)) + 1


def write_episode_video(path: str | os.PathLike, config: Mapping[str, Any], traj: Mapping[str, np.ndarray],
                        opts: VideoOptions = VideoOptions(), *,
                        on_frame: Callable[[float, np.ndarray], None] | None = None,
                        origin: Mapping[str, Any] | None = None) -> int:
    """Render the saved trajectory to ``path`` (.mp4 or .gif); returns the number of frames.
    ``on_frame(t, frame)`` is called after each frame (a progress bar)."""
    from ..output.video import write_video
    model, spec = _model_and_legs(config)
    _folder_of(path)
    return write_video(path, model, traj["time"], traj["qpos"], fps=opts.fps, width=opts.width,
                       height=opts.height, camera=opts.camera,
                       track_body=None if opts.camera else spec.root_body,
                       footfall=_footfall(traj) if opts.overlay else None, leg_names=spec.leg_names,
                       shadows=opts.shadows, on_frame=on_frame, captions=_captions(traj),
                       comment=json.dumps(provenance(config, origin), sort_keys=True, default=str))


def provenance(config: Mapping[str, Any], origin: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """What produced a video or a recording, carried inside it (they are often moved away from the
    run's folder): the episode's config, the versions and the seed, and ``origin``'s entries over
    them (a ramp's omega_ramp; for a saved run rendered again, the run's own versions, with today's
    as rendered_by). A video's comment is it as one JSON object, a recording's properties its entries."""
    from ..output.files import versions
    return {"config": dict(config), "versions": versions(), "seed": int(config.get("seed", 0)), **dict(origin or {})}


def _captions(traj: Mapping[str, np.ndarray]) -> list[tuple[float, str]] | None:
    """A ramp episode's captions (its segments' start times and texts), if it has any."""
    if "caption_time" not in traj:
        return None
    return [(float(t), str(c)) for t, c in zip(traj["caption_time"], traj["caption_text"])]


def write_episode_recording(path: str | os.PathLike, config: Mapping[str, Any], traj: Mapping[str, np.ndarray],
                            *, reduced: Mapping[str, np.ndarray] | None = None,
                            reduced_times: np.ndarray | None = None,
                            origin: Mapping[str, Any] | None = None) -> None:
    """Save the episode (scene, series, footfall; optionally a reduced run beside it) as an .rrd."""
    from ..output.recording import write_recording
    model, spec = _model_and_legs(config)
    _folder_of(path)
    series = {k: np.asarray(traj[k]) for k in SERIES if k in traj}
    write_recording(path, model, traj["time"], traj["qpos"], series, _footfall(traj), spec.leg_names,
                    reduced=reduced, reduced_times=reduced_times,
                    recording_name=f"gaitshift {config['model']} "
                    + (f"omega ramp from {config.get('omega')}" if "caption_time" in traj else f"omega={config.get('omega')}"),
                    properties=provenance(config, origin))
