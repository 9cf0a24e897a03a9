"""Stills from an episode video, for the README: one frame, or a labelled grid of frames.

    python tools/stills.py runs/episode/episode.mp4 --at 15 --out docs/episode_still.png
    python tools/stills.py runs/ramp/ramp.mp4 --at "39.3:ω_m 1.6 up: trot" --at "..." \
        --title "gaitshift run quadruped --omega-ramp 0.4:4.8:0.4 --duration 240 (seed 0)" \
        --out docs/ramp_quadruped_stills.png

Each --at is a time in seconds of video, optionally with a label after a colon. One --at without
a label writes that frame as it is; otherwise the frames are tiled two to a row under their labels.
The PNG is written under a temporary name and then renamed.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

import numpy as np


def frames_at(video: str, times: list[float]) -> list[np.ndarray]:
    """The frames nearest to each time (s), through imageio's ffmpeg reader (imageio-ffmpeg)."""
    import imageio.v2 as imageio
    reader = imageio.get_reader(video, "ffmpeg")
    try:
        fps = float(reader.get_meta_data().get("fps") or 30.0)
        n = reader.count_frames()
        bad = [t for t in times if not 0 <= int(round(t * fps)) < n]
        if bad:
            raise SystemExit(f"stills: {video} has no frame at {', '.join(f'{t:g} s' for t in bad)} "
                             f"({n / fps:.1f} s long); give times inside the video")
        return [reader.get_data(int(round(t * fps))) for t in times]
    finally:
        reader.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("video", help="an episode's MP4 (gaitshift run ... --video)")
    p.add_argument("--at", action="append", required=True, metavar="SECONDS[:LABEL]",
                   help="a frame's time in the video, optionally labelled; repeat for a grid")
    p.add_argument("--title", default="", help="a title above the grid")
    p.add_argument("--out", required=True, help="the PNG to write")
    a = p.parse_args(argv)
    times, labels = [], []
    for spec in a.at:
        t, _, label = spec.partition(":")
        try:
            times.append(float(t))
        except ValueError:
            p.error(f"--at {spec!r}: write SECONDS or SECONDS:LABEL")
        labels.append(label)
    if not os.path.isfile(a.video):
        p.error(f"{a.video} does not exist; give an episode's MP4")
    if not a.out.lower().endswith(".png"):
        p.error(f"--out {a.out}: the stills are a PNG; give a name ending in .png")
    frames = frames_at(a.video, times)
    out = Path(a.out)
    tmp = out.with_name(out.name + ".tmp.png")
    if len(frames) == 1 and not labels[0] and not a.title:
        import imageio.v2 as imageio
        imageio.imwrite(tmp, frames[0])
    else:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        cols = min(2, len(frames))
        rows = math.ceil(len(frames) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.04 * rows), squeeze=False)
        for ax in axes.flat:
            ax.axis("off")
        for ax, frame, label in zip(axes.flat, frames, labels):
            ax.imshow(frame)
            ax.set_title(label, fontsize=10)
        if a.title:
            fig.suptitle(a.title, fontsize=10)
        fig.tight_layout()
        fig.savefig(tmp, dpi=100)
        plt.close(fig)
    os.replace(tmp, out)
    print(f"stills: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
