"""Videos and rerun recordings of embodied episodes, fresh or re-rendered from a saved run folder.

Glue between an episode's trajectory (``episode.save`` layout: config.json, trajectory.npz) and the
output room (render, video, recording); simulation never imports this.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import GaitshiftError

SERIES = ("theta", "sin_theta", "model_loads", "foot_loads", "g_x", "g_y", "psi", "forward_speed")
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


def load_run(run_dir: str | os.PathLike) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The saved config and trajectory of ``gaitshift run --out DIR``."""
    d = Path(run_dir)
    cfg_path, traj_path = d / "config.json", d / "trajectory.npz"
    for p in (cfg_path, traj_path):
        if not p.is_file():
            raise GaitshiftError(f"{d} is not a gaitshift run folder: {p.name} is missing")
    config = json.loads(cfg_path.read_text())["config"]
    with np.load(traj_path) as z:
        traj = {k: z[k] for k in z.files}
    if "qpos" not in traj:
        raise GaitshiftError(f"{traj_path} holds no qpos (the run was saved without its trajectory)")
    return config, traj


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
    (created like --out), permissions, and a frame size the model's framebuffer cannot hold."""
    from ..output.files import ensure_dir
    from ..output.render import check_frame_size
    from ..output.video import SUFFIXES, prepare_output
    for path, suffixes in ((video, SUFFIXES), (rrd, (".rrd",))):
        if path:
            ensure_dir(Path(path).parent if str(Path(path).parent) else ".")
            _, probe = prepare_output(path, suffixes)
            probe.unlink()
    if video:
        model, _ = _model_and_legs(config)
        check_frame_size(model, opts.width, opts.height)


def write_episode_video(path: str | os.PathLike, config: Mapping[str, Any], traj: Mapping[str, np.ndarray],
                        opts: VideoOptions = VideoOptions()) -> int:
    """Render the saved trajectory to ``path`` (.mp4 or .gif); returns the number of frames."""
    from ..output.video import write_video
    model, spec = _model_and_legs(config)
    return write_video(path, model, traj["time"], traj["qpos"], fps=opts.fps, width=opts.width,
                       height=opts.height, camera=opts.camera,
                       track_body=None if opts.camera else spec.root_body,
                       footfall=_footfall(traj) if opts.overlay else None, leg_names=spec.leg_names,
                       shadows=opts.shadows)


def write_episode_recording(path: str | os.PathLike, config: Mapping[str, Any], traj: Mapping[str, np.ndarray],
                            *, reduced: Mapping[str, np.ndarray] | None = None,
                            reduced_times: np.ndarray | None = None) -> None:
    """Save the episode (scene, series, footfall; optionally a reduced run beside it) as an .rrd."""
    from ..output.recording import write_recording
    model, spec = _model_and_legs(config)
    series = {k: np.asarray(traj[k]) for k in SERIES if k in traj}
    write_recording(path, model, traj["time"], traj["qpos"], series, _footfall(traj), spec.leg_names,
                    reduced=reduced, reduced_times=reduced_times,
                    recording_name=f"gaitshift {config['model']} omega={config.get('omega')}")
