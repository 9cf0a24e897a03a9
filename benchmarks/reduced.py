"""Benchmark: the quadruped's up-and-down omega sweep, compiled RK4 against scipy's solve_ivp.

Sweep: omega 0.5 -> 4.5 by 0.05 (81 points), up and down, 200 time units per point, dt 0.01.
gaitshift runs the two directions as two lanes of one batch, one compiled call per point.
solve_ivp (RK45, rtol 1e-6) does the same work per point on the numpy right-hand side; it is
timed on a few points and scaled to the sweep. Medians of repeats (the machine is noisy).

    python benchmarks/reduced.py [--repeats 5] [--ivp-points 4]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from gaitshift.experiments.sweep import continuation, grid, lanes_for
from gaitshift.reduced.models import get_model
from gaitshift.reduced.simulate import ReducedRunner, RunSettings

SETTINGS = RunSettings(t_transient=100.0, t_measure=100.0, dt=0.01)


def sweep_seconds(model) -> float:
    runner = ReducedRunner(model, settings=SETTINGS)
    t = time.perf_counter()
    continuation(runner, "omega", lanes_for(grid(0.5, 4.5, 0.05), True), seed=0, progress=False)
    return time.perf_counter() - t


def ivp_seconds_per_point(model, n_points: int) -> float:
    rng = np.random.default_rng(0)
    times = []
    for omega in np.linspace(0.5, 4.5, n_points):
        p = model.make_params(omega=float(omega))
        x0 = model.initial_state(rng)
        t = time.perf_counter()
        solve_ivp(lambda _t, s: model.rhs(s, p), (0.0, 200.0), x0, method="RK45", rtol=1e-6,
                  t_eval=np.arange(0.0, 200.0, 0.05))
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--ivp-points", type=int, default=4)
    args = ap.parse_args()
    model = get_model("quadruped")
    n_points = len(grid(0.5, 4.5, 0.05)) * 2
    sweep_seconds(model)  # compile / load the cache
    ours = statistics.median(sweep_seconds(model) for _ in range(args.repeats))
    ivp = ivp_seconds_per_point(model, args.ivp_points) * n_points
    steps = n_points * round(200.0 / SETTINGS.dt)
    print(f"points: {n_points} (81 omega values x up/down), 200 time units each, dt {SETTINGS.dt}")
    print(f"gaitshift sweep (median of {args.repeats}): {ours:.3f} s   {steps / ours / 1e6:.2f} M trajectory-steps/s")
    print(f"solve_ivp RK45 rtol 1e-6 (median of {args.ivp_points} points, scaled): {ivp:.1f} s")
    print(f"ratio solve_ivp / gaitshift: {ivp / ours:.1f}x")


if __name__ == "__main__":
    main()
