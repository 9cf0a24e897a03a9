"""Linear stability of the CPG models' standstill, from numerical Jacobians.

Standstill: every leg held at the same phase theta* in stance, the trunk at rest. With the resting
load N0 = m / n_legs, d(theta)/dt = omega - N0 cos(theta*) = 0 gives cos(theta*) = omega / N0, and the
stable branch has sin(theta*) < 0 (theta* in (3 pi/2, 2 pi)); it exists while omega <= N0. The
springs' forcing cancels there because every leg has the same sin(theta*) and each mode's forcing
coefficients sum to zero.

The Jacobian is taken by central differences of the model's numpy right-hand side (not from any
formula), its eigenvalues by numpy, and the threshold by bisection on the largest real part.

``stance_forcing`` c scales how strongly a leg in stance drives the springs: the reduced models force
them with sin(theta) over the whole cycle (c = 1), while a body's theta -> joint-target map may
extend a stance leg by only a fraction of the lift it gives in swing (the quadruped's ``stance_push``,
docs/embodied.md section 12.7). Every leg is in stance at the standstill, so there the forcing's
theta-derivative, the only theta-dependence of the spring rows, is scaled by c: exact for the
linearisation, whatever the map does in swing.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..errors import GaitshiftError
from .models import ReducedModel


def numerical_jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of f at x (error O(eps^2))."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = eps
        cols.append((f(x + dx) - f(x - dx)) / (2.0 * eps))
    return np.stack(cols, axis=1)


def standstill_state(model: ReducedModel, params: Any) -> np.ndarray:
    """The symmetric standstill fixed point; GaitshiftError if omega exceeds the resting load."""
    n_legs = len(model.leg_names)
    n0 = params.m / n_legs
    if params.omega > n0:
        raise GaitshiftError(f"no standstill for omega = {params.omega} > m/{n_legs} = {n0}")
    state = np.zeros(len(model.state_names))
    state[:n_legs] = 2.0 * np.pi - math.acos(params.omega / n0)
    return state


def standstill_eigenvalues(model: ReducedModel, params: Any, stance_forcing: float = 1.0) -> np.ndarray:
    """Eigenvalues of the Jacobian at the standstill, sorted by decreasing real part (``stance_forcing``:
    the module docstring)."""
    if not (math.isfinite(stance_forcing) and stance_forcing >= 0):
        raise GaitshiftError(f"stance_forcing must be a finite number >= 0 (1: the plain model), got {stance_forcing}")
    x = standstill_state(model, params)
    residual = float(np.max(np.abs(model.rhs(x, params))))
    # relative to the terms that cancel there (omega and N0 cos theta*): exact up to rounding
    scale = max(1.0, abs(float(params.omega)), float(params.m) / len(model.leg_names))
    if not residual <= 1e-12 * scale:
        raise GaitshiftError(f"the standstill is not a fixed point to rounding for these parameters "
                             f"(|f| = {residual:g} at scale {scale:g}); use parameters of order 1")
    jac = numerical_jacobian(lambda s: model.rhs(s, params), x)
    n_legs = len(model.leg_names)
    jac[n_legs:, :n_legs] *= stance_forcing
    eig = np.linalg.eigvals(jac)
    return eig[np.argsort(-eig.real, kind="stable")]


def source_eigenvalues(params: Any) -> np.ndarray:
    """The source's Eq. (6) for the biped, with its typo corrected (sqrt(4k - gamma^2) / 2).

    It keeps the in-phase leg mode and the bare spring, and drops the g_x coupling of the
    antiphase leg mode (see README, "Biped standstill").
    """
    c = 2.0 * params.omega / params.m
    lam1 = -(params.m / 2.0) * math.sqrt(max(0.0, 1.0 - c * c))
    disc = complex(4.0 * params.k_x - params.gamma_x ** 2)
    root = np.sqrt(disc) / 2.0
    return np.array([lam1, -params.gamma_x / 2.0 + 1j * root, -params.gamma_x / 2.0 - 1j * root])


def standstill_threshold(model: ReducedModel, params: Any, tol: float = 1e-10, stance_forcing: float = 1.0) -> float:
    """Smallest omega at which the standstill's largest eigenvalue real part reaches zero (the
    resting load m / n_legs, where the standstill ceases to exist, if it stays stable up to there)."""
    n0 = params.m / len(model.leg_names)

    def growth(omega: float) -> float:
        return float(standstill_eigenvalues(model, dataclasses.replace(params, omega=omega),
                                            stance_forcing)[0].real)

    lo, hi = 1e-9 * n0, n0 * (1.0 - 1e-12)
    if growth(lo) >= 0:
        return 0.0
    if growth(hi) < 0:
        return n0
    while hi - lo > tol * n0:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if growth(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class SimulatedGrowth:
    omega: float
    rate: float
    """Fitted exponential rate of the distance from the standstill."""
    outcome: str
    """'decays' or 'grows'."""


def simulated_growth(model: ReducedModel, params: Any, *, amplitude: float = 1e-6,
                     duration: float = 40.0, seed: int = 0) -> SimulatedGrowth:
    """Start next to the standstill and fit the rate at which the deviation decays or grows.

    Uses scipy's solve_ivp (DOP853, rtol 1e-11) on the plain equations, independent of the kernel.
    The fit uses the second half of the run, after the slowest mode dominates; the deviation stays
    far below O(1), so it measures the linear rate.
    """
    from scipy.integrate import solve_ivp

    x0 = standstill_state(model, params)
    rng = np.random.default_rng(seed)
    d0 = rng.normal(size=x0.size)
    d0 *= amplitude / np.linalg.norm(d0)
    t_eval = np.linspace(0.0, duration, 401)
    sol = solve_ivp(lambda t, s: model.rhs(s, params), (0.0, duration), x0 + d0, method="DOP853",
                    rtol=1e-11, atol=1e-15, t_eval=t_eval)
    dist = np.linalg.norm(sol.y.T - x0, axis=1)
    half = t_eval >= duration / 2
    rate = float(np.polyfit(t_eval[half], np.log(dist[half]), 1)[0])
    return SimulatedGrowth(params.omega, rate, "grows" if rate > 0 else "decays")
