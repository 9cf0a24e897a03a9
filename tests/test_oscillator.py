"""The one compiled oscillator and load (reduced/oscillator.py) against the numpy reference."""
from __future__ import annotations

import numpy as np

from gaitshift.reduced import quadruped
from gaitshift.reduced.oscillator import leg_load, phase_rate


def test_compiled_loads_and_rate_are_the_reference_bit_for_bit():
    rng = np.random.default_rng(3)
    p = quadruped.QuadrupedParams(omega=1.7, m=2.3)
    for _ in range(200):
        state = rng.normal(0.0, 1.0, 10)
        ref_n = quadruped.loads(state, p)
        ref_rate = p.omega - ref_n * np.cos(state[:4])
        for i in range(4):
            n = leg_load(p.m / 4.0, quadruped.A_X[i], state[4], quadruped.A_Y[i], state[6], quadruped.A_PSI[i],
                         state[8])
            assert n == ref_n[i]
            assert phase_rate(p.omega, n, float(np.cos(state[i]))) == ref_rate[i]


def test_the_equations_as_the_spec_writes_them():
    """Eq. (1)-(2) and (3)-(5) written out term by term from the spec (shared/spec/models.md, with
    its default parameters), not from the package's A arrays: the models' right-hand sides agree at
    random states to rounding. (The kernels are checked against these right-hand sides elsewhere.)"""
    from gaitshift.reduced import biped
    rng = np.random.default_rng(11)
    p = quadruped.QuadrupedParams(omega=1.3)
    assert (p.m, p.gamma_x, p.gamma_y, p.gamma_psi, p.k_x, p.k_y, p.k_psi) == (2.0, 3.0, 4.0, 2.0, 4.0, 16.0, 4.0)
    for _ in range(20):
        y = rng.normal(0.0, 1.5, 10)
        t1, t2, t3, t4, gx, vx, gy, vy, ps, vp = y
        s1, s2, s3, s4 = np.sin([t1, t2, t3, t4])
        n = [p.m / 4 - gx + gy + ps, p.m / 4 + gx + gy - ps, p.m / 4 - gx - gy - ps, p.m / 4 + gx - gy + ps]
        want = [p.omega - n[0] * np.cos(t1), p.omega - n[1] * np.cos(t2), p.omega - n[2] * np.cos(t3),
                p.omega - n[3] * np.cos(t4),
                vx, -p.gamma_x * vx - p.k_x * gx + s1 - s2 + s3 - s4,
                vy, -p.gamma_y * vy - p.k_y * gy - s1 - s2 + s3 + s4,
                vp, -p.gamma_psi * vp - p.k_psi * ps - s1 + s2 + s3 - s4]
        np.testing.assert_allclose(quadruped.rhs(y, p), want, rtol=0, atol=1e-12)
    b = biped.BipedParams(omega=0.8)
    assert (b.m, b.gamma_x, b.k_x) == (2.0, 1.0, 4.0)
    for _ in range(20):
        t1, t2, gx, vx = y = rng.normal(0.0, 1.5, 4)
        want = [b.omega - (b.m / 2 - gx) * np.cos(t1), b.omega - (b.m / 2 + gx) * np.cos(t2), vx,
                -b.gamma_x * vx - b.k_x * gx + np.sin(t1) - np.sin(t2)]
        np.testing.assert_allclose(biped.rhs(y, b), want, rtol=0, atol=1e-12)
