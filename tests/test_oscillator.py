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
