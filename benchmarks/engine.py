"""The batched engine (mujoco.batch) against MuJoCo's own loops, all measured in the same run.

    python benchmarks/engine.py [--duration 10] [--repeats 3] [--plot docs/engine_scaling.png] [--sweep]

Physics steps per second of simulation (medians of the repeats):
- bare C loop: one ``mujoco.mj_step(model, data, nstep)`` call, the body standing with its ctrl
  held (``mj_step`` takes no controller; the ceiling of what one core does with no Python at all);
- open-loop batch: the same ``Batch`` stepping the closed loop's own recorded controls, one
  ``step(nstep=5)`` per 10 ms control period (the same motion and contacts, no controller);
- closed loop: ``engine.run_batch`` (read, control, record, terminate compiled over every
  simulation, physics on the batch's threads).
Then the scaling table over nsim 1 ... 64 and threads 1, 2 (closed loop, sim-steps/s), and with
``--sweep`` the README's embodied sweep (0.2 ... 5 by 0.2, up and down, 20 s / 40 s per point) timed
as a user runs it: local worker processes (each a batch of its lanes) against one process stepping
both lanes in a 2-thread batch.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import mujoco
import numpy as np
from mujoco.batch import Batch

from gaitshift.experiments.engine import run_batch
from gaitshift.experiments.episode import make_config
from gaitshift.models.names import model_path


def _median(f, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def configs(n: int, duration: float) -> list:
    return [make_config(model="quadruped", omega=1.2 + 0.05 * (i % 20), duration=duration, seed=i, record=False)
            for i in range(n)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--plot", default=None, help="write the scaling curve as a PNG")
    ap.add_argument("--sweep", action="store_true", help="also time the README's embodied sweep")
    args = ap.parse_args()
    model = mujoco.MjModel.from_xml_path(str(model_path("quadruped")))
    nsub = 5
    c1 = make_config(model="quadruped", omega=1.5, duration=args.duration, seed=0)
    run_batch([c1])  # compile
    steps = int(round(args.duration / model.opt.timestep))
    ctrl = run_batch([c1])[0].trajectory["ctrl"]

    data = mujoco.MjData(model)

    def bare():
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_step(model, data, nstep=steps)

    def open_loop(nsim: int, nthread: int):
        b = Batch(model, nsim, nthread=nthread, persistent=True)
        b.reset(keyframe=0, stage=mujoco.mjtStage.mjSTAGE_VEL)
        for f in ("xmat", "xpos", "subtree_com", "sensordata", "actuator_force", "actuator_velocity"):
            b.bind(f)  # the closed loop binds (and so copies out) the same fields
        bctrl = b.bind("ctrl")

        def run():
            for k in range(len(ctrl) - 1):
                bctrl[:] = ctrl[k]
                b.step(nstep=nsub, stage=mujoco.mjtStage.mjSTAGE_VEL)
        return run

    one = [make_config(model="quadruped", omega=1.5, duration=args.duration, seed=0, record=False)]
    t_bare = _median(bare, args.repeats)
    t_open = _median(open_loop(1, 1), args.repeats)
    t_closed = _median(lambda: run_batch(one, nthread=1), args.repeats)
    n_ctrl_steps = (len(ctrl) - 1) * nsub
    print(f"one simulation, {args.duration:g} s of body time (median of {args.repeats}):")
    print(f"  bare C loop mj_step(nstep)      {steps / t_bare:9.0f} steps/s")
    print(f"  open-loop batch, same controls  {n_ctrl_steps / t_open:9.0f} steps/s")
    print(f"  closed loop (engine)            {n_ctrl_steps / t_closed:9.0f} steps/s   "
          f"= {t_open / t_closed:.2f} of the open-loop batch, {(n_ctrl_steps / t_closed) / (steps / t_bare):.2f} of bare mj_step")

    rows = []
    print("\nclosed-loop scaling (sim-steps/s; open loop in brackets):")
    print(f"{'nsim':>5} {'1 thread':>22} {'2 threads':>22} {'speed-up':>9}")
    for nsim in (1, 2, 4, 8, 16, 32, 64):
        cs = configs(nsim, args.duration)
        rates = []
        for nth in (1, 2):
            t = _median(lambda: run_batch(cs, nthread=nth), max(1, args.repeats - 1))
            to = _median(open_loop(nsim, nth), max(1, args.repeats - 1))
            rates.append((nsim * n_ctrl_steps / t, nsim * n_ctrl_steps / to))
        rows.append((nsim, rates))
        print(f"{nsim:5d} {rates[0][0]:10.0f} [{rates[0][1]:9.0f}] {rates[1][0]:10.0f} [{rates[1][1]:9.0f}] "
              f"{rates[1][0] / rates[0][0]:8.2f}x")
    if args.plot:
        from matplotlib.figure import Figure
        fig = Figure(figsize=(6.5, 4))
        ax = fig.subplots()
        ns = [r[0] for r in rows]
        for j, (nth, color) in enumerate(((1, "tab:blue"), (2, "tab:orange"))):
            ax.plot(ns, [r[1][j][0] for r in rows], "o-", color=color, label=f"closed loop, {nth} thread(s)")
            ax.plot(ns, [r[1][j][1] for r in rows], "x--", color=color, alpha=0.6, label=f"open loop, {nth} thread(s)")
        ax.axhline(steps / t_bare, color="k", ls=":", label="bare mj_step, 1 core")
        ax.set_xscale("log", base=2); ax.set_xlabel("simulations in the batch"); ax.set_ylabel("sim-steps / s")
        ax.set_title("gaitshift engine: quadruped, 10 ms control, 2 ms steps"); ax.legend(fontsize=7)
        fig.savefig(args.plot, dpi=110, bbox_inches="tight")
        print(f"wrote {args.plot}")

    if args.sweep:
        print("\nREADME embodied sweep (0.2 ... 5 by 0.2, up and down), wall time with start-up:")
        for label, extra in (("local, 2 workers (a batch each)", ["--executor", "local", "--workers", "2"]),
                             ("one process, 2-thread batch", ["--executor", "serial", "--workers", "2"])):
            times = []
            for _ in range(max(1, args.repeats - 1)):
                with tempfile.TemporaryDirectory() as tmp:
                    t = time.perf_counter()
                    subprocess.run([sys.executable, "-m", "gaitshift.cli", "sweep", "embodied-quadruped", "--from", "0.2",
                                    "--to", "5", "--step", "0.2", "--both-directions", "--no-progress",
                                    "--out", os.path.join(tmp, "s"), *extra], check=True, capture_output=True)
                    times.append(time.perf_counter() - t)
            print(f"  {label:34s} {statistics.median(times):6.2f} s")


if __name__ == "__main__":
    main()
