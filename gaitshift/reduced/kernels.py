"""Compiled right-hand sides of the three reduced models, for ``integrate.integrate_lanes``.

Each model has ``*_rhs(y, p, dydt)``, ``*_observe(y, dydt, p, acc)`` and ``*_project(y)``; the
dispatchers ``rhs``/``observe``/``project`` select one by model id. (A branch on an integer costs
nothing next to the arithmetic; numba cannot cache a function that takes functions as arguments,
and an uncached quadruped kernel costs 5 s of compilation at every start.)

The CPG models carry each leg's phasor (cos theta, sin theta) in the kernel state beside the
unwrapped theta: d(cos)/dt = -sin * theta', d(sin)/dt = cos * theta'. The step loop then needs no
sine or cosine at all (they dominated the cost); ``project`` renormalises the phasors after every step,
so they stay on the unit circle, and they agree with theta to the integrator's own error (tested
against scipy's solve_ivp on the plain equations).

Kernel layouts (the numpy models in quadruped.py / biped.py / kik.py are the reference):
quadruped y = [theta(4), cos(4), sin(4), g_x, g_x', g_y, g_y', psi, psi'],
          p = [omega, m, gamma_x, gamma_y, gamma_psi, k_x, k_y, k_psi]
biped     y = [theta(2), cos(2), sin(2), g_x, g_x'],           p = [omega, m, gamma_x, k_x]
kik       y = [X, X', Y1, Y1', Y2, Y2', Y],                    p = [m, a, b, k_x, k_y, phase, cos delta, sin delta]
"""
from __future__ import annotations

import math

import numba as nb

from . import biped, quadruped
from .oscillator import leg_load, phase_rate


# ---------------------------------------------------------------- quadruped (Eq. 1-2)


# The load-shift coefficients A of Eq. (1) and (3)-(4), from the models (the controller takes the
# same arrays through models/names.py); numba freezes them as constants. Multiplying by +-1 and
# adding in the same order as the written-out signs gives the same floats.
_QA_X, _QA_Y, _QA_PSI = quadruped.A_X.copy(), quadruped.A_Y.copy(), quadruped.A_PSI.copy()
_BA_X = biped.A_X.copy()


@nb.njit(cache=True)
def _quadruped_loads(y, p):
    base = 0.25 * p[1]
    gx, gy, ps = y[12], y[14], y[16]
    return (leg_load(base, _QA_X[0], gx, _QA_Y[0], gy, _QA_PSI[0], ps),
            leg_load(base, _QA_X[1], gx, _QA_Y[1], gy, _QA_PSI[1], ps),
            leg_load(base, _QA_X[2], gx, _QA_Y[2], gy, _QA_PSI[2], ps),
            leg_load(base, _QA_X[3], gx, _QA_Y[3], gy, _QA_PSI[3], ps))


@nb.njit(cache=True)
def quadruped_rhs(y, p, d):
    omega = p[0]
    n = _quadruped_loads(y, p)
    for i in range(4):
        c = y[4 + i]
        s = y[8 + i]
        w = phase_rate(omega, n[i], c)
        d[i] = w
        d[4 + i] = -s * w
        d[8 + i] = c * w
    # Eq. (2): each mode is forced by -A . sin(theta)
    fx = -p[2] * y[13] - p[5] * y[12]
    fy = -p[3] * y[15] - p[6] * y[14]
    fp = -p[4] * y[17] - p[7] * y[16]
    for i in range(4):
        s = y[8 + i]
        fx -= _QA_X[i] * s
        fy -= _QA_Y[i] * s
        fp -= _QA_PSI[i] * s
    d[12] = y[13]
    d[13] = fx
    d[14] = y[15]
    d[15] = fy
    d[16] = y[17]
    d[17] = fp


@nb.njit(cache=True)
def quadruped_observe(y, d, p, acc):
    """acc[0] += load-weighted stance sweep speed (README, "mean speed v")."""
    n = _quadruped_loads(y, p)
    v = 0.0
    for i in range(4):
        s = y[8 + i]
        if s < 0.0 and n[i] > 0.0:
            v += n[i] * (-s) * d[i]
    acc[0] += v


@nb.njit(cache=True)
def quadruped_project(y):
    for i in range(4):
        r = math.sqrt(y[4 + i] * y[4 + i] + y[8 + i] * y[8 + i])
        y[4 + i] /= r
        y[8 + i] /= r



# ---------------------------------------------------------------- biped (Eq. 3-5)


@nb.njit(cache=True)
def _biped_loads(y, p):
    half_m = 0.5 * p[1]
    gx = y[6]
    return (leg_load(half_m, _BA_X[0], gx, 0.0, 0.0, 0.0, 0.0),
            leg_load(half_m, _BA_X[1], gx, 0.0, 0.0, 0.0, 0.0))


@nb.njit(cache=True)
def biped_rhs(y, p, d):
    omega = p[0]
    gx = y[6]
    n0, n1 = _biped_loads(y, p)
    w0 = phase_rate(omega, n0, y[2])
    w1 = phase_rate(omega, n1, y[3])
    d[0] = w0
    d[1] = w1
    d[2] = -y[4] * w0
    d[3] = -y[5] * w1
    d[4] = y[2] * w0
    d[5] = y[3] * w1
    d[6] = y[7]
    d[7] = -p[2] * y[7] - p[3] * gx - _BA_X[0] * y[4] - _BA_X[1] * y[5]


@nb.njit(cache=True)
def biped_observe(y, d, p, acc):
    n0, n1 = _biped_loads(y, p)
    v = 0.0
    if y[4] < 0.0 and n0 > 0.0:
        v += n0 * (-y[4]) * d[0]
    if y[5] < 0.0 and n1 > 0.0:
        v += n1 * (-y[5]) * d[1]
    acc[0] += v


@nb.njit(cache=True)
def biped_project(y):
    for i in range(2):
        r = math.sqrt(y[2 + i] * y[2 + i] + y[4 + i] * y[4 + i])
        y[2 + i] /= r
        y[4 + i] /= r



# ---------------------------------------------------------------- KIK (Eq. 7-10)


@nb.njit(cache=True)
def _phase_plane(x, v, omega):
    """(cos phi, sin phi) of phi = atan2(-v / omega, x); (0, 0) at the origin."""
    r = math.sqrt(x * x + (v / omega) * (v / omega))
    if r == 0.0:
        return 0.0, 0.0
    return x / r, -v / (omega * r)


@nb.njit(cache=True)
def _window_push(u, w, cd, sd, b):
    """(g(theta), g(theta + pi)) for theta = phi + delta, (u, w) = (cos, sin) phi, (cd, sd) = (cos, sin) delta."""
    c = u * cd - w * sd
    s = u * sd + w * cd
    g = -2.0 * b * s * c
    return (g if (c < 0.0 and s > 0.0) else 0.0), (g if (s < 0.0 and c > 0.0) else 0.0)


@nb.njit(cache=True)
def _kik_pushes(y, p):
    """g(theta_1), g(theta_2); theta from the sway (p[5] == 0) or each leg's own phase plane."""
    b, cd, sd = p[2], p[6], p[7]
    if p[5] == 0.0:  # hip-sway phase: theta_1 = phi + delta, theta_2 = theta_1 + pi
        u, w = _phase_plane(y[0], y[1], math.sqrt(p[3]))
        g1, g2 = _window_push(u, w, cd, sd, b)
    else:  # each leg's own phase, same offset
        omega_y = math.sqrt(p[4])
        u1, w1 = _phase_plane(y[2], y[3], omega_y)
        u2, w2 = _phase_plane(y[4], y[5], omega_y)
        g1 = _window_push(u1, w1, cd, sd, b)[0]
        g2 = _window_push(u2, w2, cd, sd, b)[0]
    return g1, g2


@nb.njit(cache=True)
def kik_rhs(y, p, d):
    m, a = p[0], p[1]
    g1, g2 = _kik_pushes(y, p)
    X = y[0]
    d[0] = y[1]
    d[1] = -y[1] - p[3] * X + g1 - g2
    d[2] = y[3]
    d[3] = -(m + a * X) * y[3] - p[4] * y[2] + g1
    d[4] = y[5]
    d[5] = -(m - a * X) * y[5] - p[4] * y[4] + g2
    d[6] = (m + X) * y[3] * g1 + (m - X) * y[5] * g2


@nb.njit(cache=True)
def kik_observe(y, d, p, acc):
    """acc = [sum of Y', max X, min X] over the measured steps."""
    acc[0] += d[6]
    if y[0] > acc[1]:
        acc[1] = y[0]
    if y[0] < acc[2]:
        acc[2] = y[0]


QUADRUPED, BIPED, KIK = 0, 1, 2
"""Model ids of the dispatchers below."""


@nb.njit(cache=True)
def rhs(model, y, p, d):
    if model == QUADRUPED:
        quadruped_rhs(y, p, d)
    elif model == BIPED:
        biped_rhs(y, p, d)
    else:
        kik_rhs(y, p, d)


@nb.njit(cache=True)
def observe(model, y, d, p, acc):
    if model == QUADRUPED:
        quadruped_observe(y, d, p, acc)
    elif model == BIPED:
        biped_observe(y, d, p, acc)
    else:
        kik_observe(y, d, p, acc)


@nb.njit(cache=True)
def project(model, y):
    if model == QUADRUPED:
        quadruped_project(y)
    elif model == BIPED:
        biped_project(y)
