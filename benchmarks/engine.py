"""The batched engine (mujoco.batch) against MuJoCo's own loops, all measured in the same run.

    python benchmarks/engine.py [--duration 10] [--repeats 5] [--plot docs/engine_scaling.png] [--sweep]

Physics steps per second of simulation (medians of the repeats):
- bare C loop: one ``mujoco.mj_step(model, data, nstep)`` call, the body standing with its ctrl
  held (``mj_step`` takes no controller; the ceiling of what one core does with no Python at all);
- open-loop batch, in C: ``Batch.rollout`` replaying the closed loop's own recorded controls, set
  before every substep in C (the same motion and contacts, no controller, no Python);
- open-loop batch, from Python: the same controls written between ``step(nstep=5)`` calls, one per
  10 ms control period (the baseline of the previous engine);
- closed loop: ``engine.run_batch`` as a user calls it (model, batch, controller set-up and the
  episode's metrics included), stepping in C (the control callback) and from Python; a 0.1 s
  episode's time is printed too, and the marginal cost of a step (the difference of the two).
Then the scaling table over nsim 1 ... 64 and threads 1, 2 (closed loop in C, sim-steps/s; the
C open loop in brackets, each member replaying its own closed-loop controls), and with ``--sweep`` the README's embodied sweep (0.2 ... 5 by 0.2, up
and down) timed as a user runs it, start-up included: 2 local worker processes stepping from
Python (the previous engine), the same stepping in C, and one process stepping both lanes in a
2-thread batch.
"""
from __future__ import annotations

import argparse
import dataclasses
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
from gaitshift.models.body import load_model
from gaitshift.models.names import model_path


def _medians(fns: list, repeats: int) -> list[float]:
    """Median wall time of each function, run in turn in every round: on a shared machine whose
    speed drifts, interleaving keeps the ratios between them fair."""
    times = [[] for _ in fns]
    for _ in range(repeats):
        for f, ts in zip(fns, times):
            t = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t)
    return [statistics.median(ts) for ts in times]


def configs(n: int, duration: float) -> list:
    return [make_config(model="quadruped", omega=1.2 + 0.05 * (i % 20), duration=duration, seed=i, record=False)
            for i in range(n)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--plot", default=None, help="write the scaling curve as a PNG")
    ap.add_argument("--sweep", action="store_true", help="also time the README's embodied sweep")
    args = ap.parse_args()
    c1 = make_config(model="quadruped", omega=1.5, duration=args.duration, seed=0)
    model = load_model(str(model_path("quadruped")))
    nsub = 5
    for stepping in ("c", "python"):
        run_batch([c1], stepping=stepping)  # compile / load the caches
    ctrl = run_batch([c1])[0].trajectory["ctrl"]
    n_ctrl_steps = (len(ctrl) - 1) * nsub
    data = mujoco.MjData(model)

    def bare():
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_step(model, data, nstep=n_ctrl_steps)

    def rollout(nsim: int, nthread: int, ctrls: np.ndarray | None = None):
        """Batch.rollout of nsim simulations, each replaying its own closed-loop controls
        (ctrls, (nsim, periods, nu); default: the single simulation's)."""
        b = Batch(model, nsim, nthread=nthread, persistent=True)
        per = ctrl[None, :-1] if ctrls is None else ctrls[:, :-1]
        u = np.ascontiguousarray(np.broadcast_to(np.repeat(per, nsub, axis=1), (nsim, n_ctrl_steps, model.nu)))
        out = {"qpos": np.zeros((nsim, n_ctrl_steps, model.nq))}

        def run():
            b.reset(keyframe=0, stage=mujoco.mjtStage.mjSTAGE_VEL)
            b.rollout(n_ctrl_steps, control=u, control_spec=int(mujoco.mjtState.mjSTATE_CTRL), out=out)
        return run

    def from_python():
        b = Batch(model, 1, nthread=1, persistent=True)
        for f in ("xmat", "xpos", "subtree_com", "sensordata", "actuator_force", "actuator_velocity"):
            b.bind(f)  # what stepping from Python binds (and so copies out)
        bctrl = b.bind("ctrl")

        def run():
            b.reset(keyframe=0, stage=mujoco.mjtStage.mjSTAGE_VEL)
            for k in range(len(ctrl) - 1):
                bctrl[:] = ctrl[k]
                b.step(nstep=nsub, stage=mujoco.mjtStage.mjSTAGE_VEL)
        return run

    one = [make_config(model="quadruped", omega=1.5, duration=args.duration, seed=0, record=False)]
    blip = [make_config(model="quadruped", omega=1.5, duration=0.1, seed=0, record=False)]
    t_bare, t_roll, t_py_open, t_c, t_py, t_fixed = _medians(
        [bare, rollout(1, 1), from_python(), lambda: run_batch(one, nthread=1, stepping="c"),
         lambda: run_batch(one, nthread=1, stepping="python"), lambda: run_batch(blip, nthread=1, stepping="c")],
        args.repeats)
    rate = lambda t: n_ctrl_steps / t  # noqa: E731
    print(f"one simulation, {args.duration:g} s of body time, {n_ctrl_steps} steps (median of {args.repeats}):")
    print(f"  bare C loop mj_step(nstep), standing   {rate(t_bare):9.0f} steps/s")
    print(f"  open-loop batch, in C (rollout)        {rate(t_roll):9.0f} steps/s")
    print(f"  open-loop batch, from Python           {rate(t_py_open):9.0f} steps/s")
    print(f"  closed loop, stepping in C             {rate(t_c):9.0f} steps/s   = {t_roll / t_c:.2f} of the C open loop, "
          f"{t_py_open / t_c:.2f} of the Python open loop, {t_bare / t_c:.2f} of bare mj_step")
    print(f"  closed loop, stepping from Python      {rate(t_py):9.0f} steps/s   = {t_roll / t_py:.2f} of the C open loop, "
          f"{t_py_open / t_py:.2f} of the Python open loop, {t_bare / t_py:.2f} of bare mj_step")
    # the marginal cost of a step: the 10 s episode less a 0.1 s one (set-up, metrics and 50 steps)
    marginal = (t_c - t_fixed) / (n_ctrl_steps - 50)
    print(f"  a 0.1 s episode (set-up, metrics, 50 steps): {1e3 * t_fixed:.1f} ms; stepping in C, the marginal step: "
          f"{1 / marginal:.0f} steps/s = {t_roll / n_ctrl_steps / marginal:.2f} of the C open loop, "
          f"{t_bare / n_ctrl_steps / marginal:.2f} of bare mj_step")

    rows = []
    print("\nclosed-loop scaling, stepping in C (sim-steps/s; C open loop in brackets):")
    print(f"{'nsim':>5} {'1 thread':>22} {'2 threads':>22} {'speed-up':>9}")
    for nsim in (1, 2, 4, 8, 16, 32, 64):
        cs = configs(nsim, args.duration)
        own = np.stack([r.trajectory["ctrl"] for r in run_batch([dataclasses.replace(c, record=True) for c in cs])])
        t1, t2, o1, o2 = _medians([lambda: run_batch(cs, nthread=1), lambda: run_batch(cs, nthread=2),
                                   rollout(nsim, 1, own), rollout(nsim, 2, own)], max(1, args.repeats - 2))
        w = nsim * n_ctrl_steps
        rates = [(w / t1, w / o1), (w / t2, w / o2)]
        rows.append((nsim, rates))
        print(f"{nsim:5d} {rates[0][0]:10.0f} [{rates[0][1]:9.0f}] {rates[1][0]:10.0f} [{rates[1][1]:9.0f}] "
              f"{rates[1][0] / rates[0][0]:8.2f}x")
    if args.plot:
        from matplotlib.figure import Figure
        fig = Figure(figsize=(6.5, 4))
        ax = fig.subplots()
        ns = [r[0] for r in rows]
        for j, (nth, color) in enumerate(((1, "tab:blue"), (2, "tab:orange"))):
            ax.plot(ns, [r[1][j][0] for r in rows], "o-", color=color, label=f"closed loop (C callback), {nth} thread(s)")
            ax.plot(ns, [r[1][j][1] for r in rows], "x--", color=color, alpha=0.6, label=f"open loop (rollout), {nth} thread(s)")
        ax.axhline(rate(t_bare), color="k", ls=":", label="bare mj_step, 1 core")
        ax.set_xscale("log", base=2); ax.set_xlabel("simulations in the batch"); ax.set_ylabel("sim-steps / s")
        ax.set_ylim(bottom=0)
        ax.set_title("gaitshift engine: quadruped, 10 ms control, 2 ms steps"); ax.legend(fontsize=7)
        fig.savefig(args.plot, dpi=110, bbox_inches="tight")
        print(f"wrote {args.plot}")

    if args.sweep:
        print("\nREADME embodied sweep (0.2 ... 5 by 0.2, up and down), wall time with start-up:")
        runs = (("local, 2 workers, stepping from Python", ["--executor", "local", "--workers", "2"], "python"),
                ("local, 2 workers, stepping in C", ["--executor", "local", "--workers", "2"], "c"),
                ("one process, 2-thread batch, in C", ["--executor", "serial", "--workers", "2"], "c"))

        def sweep(extra: list, stepping: str):
            def run():
                with tempfile.TemporaryDirectory() as tmp:
                    subprocess.run([sys.executable, "-m", "gaitshift.cli", "sweep", "embodied-quadruped", "--from", "0.2",
                                    "--to", "5", "--step", "0.2", "--both-directions", "--no-progress",
                                    "--out", os.path.join(tmp, "s"), *extra], check=True, capture_output=True,
                                   env=dict(os.environ, GAITSHIFT_STEPPING=stepping))
            return run
        times = _medians([sweep(extra, st) for _, extra, st in runs], max(1, args.repeats - 2))
        for (label, _, _), t in zip(runs, times):
            print(f"  {label:40s} {t:6.2f} s   = {t / times[0]:.2f} of the first")

if __name__ == "__main__":
    main()
