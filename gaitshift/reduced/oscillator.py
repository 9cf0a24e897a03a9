"""The CPG written once, compiled: the oscillator rate of Eq. (1) / (3)-(4) and the leg loads.

    d theta_i / dt = omega - b_i cos theta_i,      b_i = N_i in model time, sigma N_i on the body
    N_i = m / n + A_ix g_x + A_iy g_y + A_ipsi psi

Both plants call these: the reduced kernels (``kernels.py``: the CPG + springs) and the
controller's update (``controllers/kernel.py``: the CPG + body). Each is one expression in the
order it was written in each caller before, so no caller's numbers moved (checked with
tools/diff_outputs.py and the kernels' tests against the numpy references in quadruped.py and
biped.py, which stay as the plain versions for tests). numba compiles the calls inline.
"""
from __future__ import annotations

import numba as nb


@nb.njit(cache=True, nogil=True)
def phase_rate(omega: float, load: float, cos_theta: float) -> float:
    """d theta / dt = omega - load cos theta (``load``: N_i, or sigma N_i in body time)."""
    return omega - load * cos_theta


@nb.njit(cache=True, nogil=True)
def leg_load(base: float, a_x: float, g_x: float, a_y: float, g_y: float, a_psi: float, psi: float) -> float:
    """N_i = m/n + A_ix g_x + A_iy g_y + A_ipsi psi (``base`` = m/n; a model without g_y or psi
    passes zeros: adding +0.0 leaves every sum as it was)."""
    return base + a_x * g_x + a_y * g_y + a_psi * psi
