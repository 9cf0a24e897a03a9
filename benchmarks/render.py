"""Benchmark: our render + video pipeline against a bare mujoco.Renderer loop, and the cost of
rerun logging relative to an unlogged episode.

    .venv/bin/python benchmarks/render.py [--model-file gaitshift/models/quadruped.xml]
        [--episode real|scripted] [--width 640 --height 480 --fps 30 --duration 5 --repeats 3]
        [--no-shadows] [--json out.json]

Goals (issue 4): video fps / bare fps >= 0.9 (medians of repeats, same size, camera and flags);
rerun logging (no images) <= 10 % of the unlogged episode's time.

``--episode real`` runs gaitshift.experiments.episode.run_episode (CPG controller, 100 Hz
records) and logs its trajectory exactly as the CLI should (see ``episode_to_recording``);
``--episode scripted`` is a bare sinusoidal-control rollout of any model, recorded at every
physics step, which makes logging look as expensive as it can (the cheapest possible episode).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from gaitshift.output.recording import write_recording
from gaitshift.output.render import make_camera, sample_indices
from gaitshift.output.video import write_video

ROOT = Path(__file__).resolve().parents[1]


def rollout(model: mujoco.MjModel, duration: float, *, log_pose: bool) -> dict:
    """A scripted episode: sinusoidal controls; keeps what an episode keeps (time, qpos, a few
    series), plus the body poses when ``log_pose`` (what a logged run copies in addition)."""
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    n = int(round(duration / model.opt.timestep))
    phase = np.arange(model.nu) * np.pi / 2
    times = np.empty(n)
    qpos = np.empty((n, model.nq))
    theta = np.empty((n, 4))
    gx = np.empty(n)
    xpos = np.empty((n, model.nbody, 3)) if log_pose else None
    xquat = np.empty((n, model.nbody, 4)) if log_pose else None
    for k in range(n):
        times[k] = data.time
        qpos[k] = data.qpos
        th = 2 * np.pi * 1.5 * data.time + phase[:4] if model.nu >= 4 else np.zeros(4)
        theta[k] = th
        gx[k] = data.qpos[0]
        if model.nu:
            data.ctrl[:] = 0.3 * np.sin(2 * np.pi * 1.5 * data.time + phase)
        mujoco.mj_step(model, data)
        if log_pose:
            xpos[k] = data.xpos  # kinematics of the pre-step state, i.e. of times[k]
            xquat[k] = data.xquat
    return {"times": times, "qpos": qpos, "theta": theta, "gx": gx, "xpos": xpos, "xquat": xquat}


def episode_to_recording(traj: dict[str, np.ndarray]) -> dict:
    """The wiring from run_episode's trajectory to write_recording's arguments."""
    keys = ("theta", "sin_theta", "model_loads", "foot_loads", "g_x", "g_y", "psi", "forward_speed")
    return {"times": traj["time"], "qpos": traj["qpos"], "series": {k: traj[k] for k in keys},
            "footfall": traj["contact"]}


def series_of(ep: dict) -> dict[str, np.ndarray]:
    th = ep["theta"]
    return {"theta": np.mod(th, 2 * np.pi), "sin_theta": np.sin(th), "load_model": np.cos(th),
            "load_measured": np.cos(th) + 0.1, "g_x": ep["gx"], "g_y": ep["gx"] * 0.5,
            "psi": ep["gx"] * 0.1, "speed": np.gradient(ep["gx"], ep["times"])}


def bare_render(model, qpos_frames, width, height, shadows) -> float:
    """Frames per second of a plain mujoco.Renderer loop over the same states and camera,
    context creation included (as in ours); the frames are dropped, not encoded."""
    data = mujoco.MjData(model)
    cam = make_camera(model)
    t0 = time.perf_counter()
    with mujoco.Renderer(model, height=height, width=width) as r:
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        for q in qpos_frames:
            data.qpos[:] = q
            mujoco.mj_fwdPosition(model, data)
            r.update_scene(data, camera=cam)
            r.render()
        return len(qpos_frames) / (time.perf_counter() - t0)


def _real_episode(model_kind: str, model_file: str | None, duration: float):
    from gaitshift.experiments.episode import EpisodeConfig, run_episode
    from gaitshift.models.names import SPECS

    config = EpisodeConfig(model=model_kind, model_file=model_file, duration=duration)
    return (lambda: run_episode(config).trajectory), SPECS[model_kind].leg_names


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model-file", default=None,
                    help="MJCF file (default: the packaged model of --model)")
    ap.add_argument("--model", default="quadruped", help="quadruped or biped (real episodes)")
    ap.add_argument("--episode", choices=("real", "scripted"), default="real")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds per episode")
    ap.add_argument("--render-duration", type=float, default=3.0,
                    help="simulated seconds of the episode that are rendered")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-shadows", dest="shadows", action="store_false")
    ap.add_argument("--json", help="also write the numbers to this file")
    args = ap.parse_args(argv)

    model_file = args.model_file or str(ROOT / f"gaitshift/models/{args.model}.xml")
    model = mujoco.MjModel.from_xml_path(model_file)
    legs = ["LF", "RF", "LH", "RH"]
    if args.episode == "real":
        run, legs = _real_episode(args.model, args.model_file, args.duration)
        run()  # warm-up: numba compiles the controller kernels on the first call
        traj = run()
        times, qpos = traj["time"], traj["qpos"]
    else:
        ep = rollout(model, args.duration, log_pose=False)
        times, qpos = ep["times"], ep["qpos"]
    keep = times <= times[0] + args.render_duration
    r_times, r_qpos = times[keep], qpos[keep]
    idx = sample_indices(r_times, args.fps)
    frames_q = r_qpos[idx]

    med = statistics.median
    bare, ours = [], []
    unlogged, logged, write_only, logged_fk = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "bench.rrd"
        # The first write in a process pays one-time costs (rerun's lazy imports and setup);
        # it is timed here and reported apart from the warm medians.
        t0 = time.perf_counter()
        write_recording(Path(tmp) / "cold.rrd", model, times, qpos,
                        {"g_x": qpos[:, 0]}, None, None)
        cold_s = time.perf_counter() - t0
        for _ in range(args.repeats):  # interleaved, so drift hits both alike
            bare.append(bare_render(model, frames_q, args.width, args.height, args.shadows))
            t0 = time.perf_counter()
            n = write_video(Path(tmp) / "bench.mp4", model, r_times, r_qpos, fps=args.fps,
                            width=args.width, height=args.height, shadows=args.shadows)
            ours.append(n / (time.perf_counter() - t0))

        for _ in range(args.repeats):
            if args.episode == "real":
                t0 = time.perf_counter()
                run()
                unlogged.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                tr = run()
                t1 = time.perf_counter()
                w = episode_to_recording(tr)
                write_recording(rrd, model, w["times"], w["qpos"], w["series"], w["footfall"], legs)
                t2 = time.perf_counter()
                logged.append(t2 - t0)
                write_only.append(t2 - t1)
            else:
                t0 = time.perf_counter()
                rollout(model, args.duration, log_pose=False)
                unlogged.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                e2 = rollout(model, args.duration, log_pose=True)
                t1 = time.perf_counter()
                write_recording(rrd, model, e2["times"], None, series_of(e2),
                                np.sin(e2["theta"]) < 0, legs, body_pose=(e2["xpos"], e2["xquat"]))
                t2 = time.perf_counter()
                logged.append(t2 - t0)
                write_only.append(t2 - t1)
                t0 = time.perf_counter()
                e3 = rollout(model, args.duration, log_pose=False)
                write_recording(Path(tmp) / "fk.rrd", model, e3["times"], e3["qpos"],
                                series_of(e3), np.sin(e3["theta"]) < 0, legs)
                logged_fk.append(time.perf_counter() - t0)
        rrd_bytes = rrd.stat().st_size

    base = med(unlogged)
    res = {
        "model": model_file, "episode": args.episode, "size": f"{args.width}x{args.height}",
        "shadows": args.shadows, "frames": int(idx.size), "rows": int(times.size),
        "repeats": args.repeats, "bare_fps": med(bare), "ours_fps": med(ours),
        "ratio": med(ours) / med(bare), "episode_s": base, "record_write_s": med(write_only),
        "overhead": (med(logged) - base) / base,
        "overhead_write_only": med(write_only) / base, "rrd_bytes": rrd_bytes,
        "first_write_in_process_s": cold_s,
    }
    if logged_fk:
        res["overhead_qpos_fk"] = (med(logged_fk) - base) / base
    print(f"model {Path(model_file).name} ({args.episode} episode, {args.duration:g} s), "
          f"{res['size']}, shadows={args.shadows}, {res['frames']} frames, {res['rows']} rows, "
          f"median of {args.repeats}")
    print(f"render  bare mujoco.Renderer {res['bare_fps']:7.2f} fps")
    print(f"render  ours (render+mp4)    {res['ours_fps']:7.2f} fps   ratio {res['ratio']:.3f}"
          f"  (goal >= 0.9)")
    extra = (f", {res['overhead_qpos_fk']:.1%} if poses come from qpos by FK"
             if logged_fk else "")
    print(f"rerun   episode {base * 1e3:.1f} ms; write_recording {res['record_write_s'] * 1e3:.1f} ms;"
          f" overhead {res['overhead']:.1%} (write alone {res['overhead_write_only']:.1%}){extra}"
          f" (goal <= 10%); {rrd_bytes / 1e6:.2f} MB; first write in a process {cold_s * 1e3:.0f} ms")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
