"""Batched fixed-step RK4, compiled with numba, independent of any one model.

A model (an integer id; ``kernels`` dispatches on it) supplies three compiled functions over its
*kernel state* y (a flat float64 vector):

- ``rhs(y, p, dydt)``: the right-hand side, written into dydt;
- ``observe(y, dydt, p, acc)``: called once per measured step with the step's initial state and
  derivative, to accumulate metrics (mean speed, sway extremes) without storing every step;
- ``project(y)``: restores an invariant after each step (the unit phasors of the CPG models).

Lanes (parameter points, sweep directions) run one after another inside one compiled call, so no
Python runs inside the step loop.

numba caches compiled code beside the sources and does not notice edits to *other* files that a
cached function calls: after editing ``kernels.py``, delete ``__pycache__/*.nbi`` / ``*.nbc``.
"""
from __future__ import annotations

import numba as nb

from .kernels import observe, project, rhs


@nb.njit(cache=True)
def integrate_lanes(model, y, params, dt, n_transient, n_measure, sample_every,
                    samples, acc, acc_samples, work):
    """Advance every lane of ``y`` (lanes, dim) in place by n_transient + n_measure RK4 steps.

    ``work`` is a (5, dim) scratch array for the stages. During the measured steps,
    ``samples[lane, j]`` receives the state at the start of measured step ``j * sample_every``,
    ``acc_samples[lane, j]`` the accumulators at that instant (the running sums over the steps
    before it, from which a mean over any whole number of strides is taken), and ``observe``
    accumulates into ``acc[lane]``.
    """
    n_lanes, dim = y.shape
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    half = 0.5 * dt
    sixth = dt / 6.0
    for lane in range(n_lanes):
        yl = y[lane]
        p = params[lane]
        a = acc[lane]
        for step in range(n_transient + n_measure):
            rhs(model, yl, p, k1)
            if step >= n_transient:
                m = step - n_transient
                if m % sample_every == 0:
                    samples[lane, m // sample_every, :] = yl
                    acc_samples[lane, m // sample_every, :] = a
                observe(model, yl, k1, p, a)
            for i in range(dim):
                tmp[i] = yl[i] + half * k1[i]
            rhs(model, tmp, p, k2)
            for i in range(dim):
                tmp[i] = yl[i] + half * k2[i]
            rhs(model, tmp, p, k3)
            for i in range(dim):
                tmp[i] = yl[i] + dt * k3[i]
            rhs(model, tmp, p, k4)
            for i in range(dim):
                yl[i] += sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            project(model, yl)
