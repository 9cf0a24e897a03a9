"""Benchmark: sweep throughput with 1 and 2 local workers, and the Dask executor's per-point overhead.

Continuation is sequential along the swept parameter, so parallel work is lanes (directions, values
of a second parameter). Each configuration runs the same lanes into a fresh store; medians of repeats.

    python benchmarks/sweeps.py [--model embodied-quadruped|reduced-quadruped] [--repeats 3]

Local workers are started (spawn) by every sweep, about 1 s each (importing mujoco, numba, and
loading the cached kernels), and that start-up is part of the time measured; Dask's workers are
started once, before the timing, as a cluster's are. The default workload (4 lanes x 13 points x
20 s of body time, ~16 s of work) is large enough for the start-up to amortise.
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from gaitshift.experiments.executor import SweepJob, run_sweep
from gaitshift.experiments.sweep import grid, lanes_for


def _job(model: str, store: Path) -> tuple[SweepJob, list]:
    if model == "reduced-quadruped":
        from gaitshift.reduced.models import get_model
        from gaitshift.reduced.simulate import ReducedRunnerSpec, RunSettings
        m = get_model("quadruped")
        # long points, so that a point's work (not process start-up) is what is measured
        spec = ReducedRunnerSpec(m.name, m.make_params(), RunSettings(t_transient=200.0, t_measure=800.0))
        lanes = lanes_for(grid(0.5, 4.0, 0.25), True, ("gamma_x", (2.0, 3.0)))
    else:
        from gaitshift.experiments.embodied_runner import EmbodiedRunnerSpec
        spec = EmbodiedRunnerSpec(model.removeprefix("embodied-"), segment_duration=20.0, slow_duration=20.0)
        lanes = lanes_for(grid(0.6, 4.2, 0.3), True, ("hip_amplitude", (0.18, 0.22)))
    return SweepJob(spec, "omega", 0, 0.01, str(store), {"benchmark": model}), lanes


def timed(model: str, executor: str, workers: int, scheduler: str | None = None) -> tuple[float, int]:
    tmp = Path(tempfile.mkdtemp(prefix="gaitshift-bench-"))
    try:
        job, lanes = _job(model, tmp)
        t = time.perf_counter()
        rows = run_sweep(job, lanes, executor=executor, workers=workers, scheduler=scheduler, progress=False)
        return time.perf_counter() - t, len(rows)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="embodied-quadruped")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    med = lambda f: statistics.median(f() for _ in range(args.repeats))  # noqa: E731
    one = med(lambda: timed(args.model, "local", 1)[0])
    two = med(lambda: timed(args.model, "local", 2)[0])
    serial, n = timed(args.model, "serial", 1)
    print(f"{args.model}: {n} points; in this process (no workers): {serial:.2f} s")
    print(f"local, 1 worker : {one:.2f} s  ({n / one:.1f} points/s)")
    print(f"local, 2 workers: {two:.2f} s  ({n / two:.1f} points/s)   speed-up {one / two:.2f}x")
    try:
        from distributed import LocalCluster
    except ImportError:
        print("dask.distributed not installed: no Dask figures")
        return
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        timed(args.model, "dask", 2, cluster.scheduler_address)  # workers import gaitshift once
        dask = med(lambda: timed(args.model, "dask", 2, cluster.scheduler_address)[0])
    print(f"dask, 2 workers : {dask:.2f} s  ({n / dask:.1f} points/s)   "
          f"per point vs local 2 workers {1000 * (dask - two) / n:+.1f} ms (local includes its start-up)")


if __name__ == "__main__":
    main()
