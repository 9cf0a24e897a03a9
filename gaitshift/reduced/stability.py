"""Linear stability of the CPG models' standstill and of their in-phase orbit (the quadruped's
pronk, the biped's hop), from numerical Jacobians.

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
from . import biped as _biped, quadruped as _quadruped
from .models import ReducedModel, get_model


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
    # as omega -> 0 the phases stop coupling to the springs, so an undamped spring (gamma 0) is
    # marginal there, its real part 0 to rounding: that is not instability from the start
    if growth(lo) > 1e-9:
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


# --- the in-phase orbit: the quadruped's pronk, the biped's hop --------------------------------
# Every leg at the same phase phi(t) with the trunk at rest is an orbit of Eq. (1)-(2) / (3)-(5) for
# the reason the standstill is a fixed point (each mode's forcing coefficients sum to zero), with
# d phi/dt = omega - N0 cos(phi): it exists where omega > N0 (below, phi stops at the standstill) and
# has period 2 pi / Omega, Omega = sqrt(omega^2 - N0^2). Its stability is that of a periodic orbit:
# the Floquet multipliers of one period's linearised flow, one of which is 1 (a shift along the orbit).
# Each trunk mode's leg pattern spans an invariant subspace with its spring (the patterns are
# orthogonal to each other and to the common shift), so each multiplier belongs to one pattern.

IN_PHASE_PATTERNS: dict[str, dict[str, np.ndarray]] = {
    "quadruped": {"bound": _quadruped.A_Y, "pace": _quadruped.A_X, "trot": _quadruped.A_PSI},
    "biped": {"walk": _biped.A_X},
}
"""Leg patterns (the A vectors of Eq. (1) / (3)-(4)) that name a perturbation of the in-phase orbit:
the gait it grows toward."""
IN_PHASE_MIN = 1.05
"""omega / N0 below which the in-phase orbit is not analysed: its stride slows without bound toward
N0 (where the legs stop) and one column of the monodromy grows like 1e6 at 1.1 N0, so the
variational equations' integration stalls there."""
PATTERN_SHARE = 0.9
"""Share of a perturbation's leg part one pattern must hold to name it alone; below, the patterns
holding more than 0.1 are named together (degenerate springs, e.g. gamma_x = gamma_psi, mix them)."""


@dataclass(frozen=True)
class InPhaseStability:
    omega: float
    period: float
    """Model time of one stride of the orbit."""
    multipliers: tuple[tuple[complex, str], ...]
    """The non-trivial Floquet multipliers with their leg patterns (IN_PHASE_PATTERNS), by
    decreasing modulus."""

    def rate(self, pattern: str | None = None) -> float:
        """log |multiplier| / period of the leading multiplier (of ``pattern``, if given): its
        perturbation's growth rate per unit of model time (< 0: it decays)."""
        mu = next((m for m, p in self.multipliers if pattern is None or p == pattern), None)
        if mu is None:
            raise GaitshiftError(f"no multiplier of pattern {pattern!r}; this orbit's: "
                                 f"{', '.join(sorted({p for _, p in self.multipliers}))}")
        return math.log(abs(mu)) / self.period

    @property
    def leading_pattern(self) -> str:
        return self.multipliers[0][1]

    @property
    def stable(self) -> bool:
        return abs(self.multipliers[0][0]) < 1.0


def in_phase_period(model: ReducedModel, params: Any) -> float:
    """Period of the in-phase orbit; GaitshiftError where the legs stop instead (omega <= N0)."""
    n0 = params.m / len(model.leg_names)
    if not params.omega > n0:
        raise GaitshiftError(f"no in-phase orbit for omega = {params.omega:g} <= m/{len(model.leg_names)} = {n0:g}: "
                             "the legs stop at the standstill")
    return 2.0 * math.pi / math.sqrt(params.omega ** 2 - n0 ** 2)


def _check_analysable(model: ReducedModel, params: Any) -> None:
    n0 = params.m / len(model.leg_names)
    in_phase_period(model, params)
    if params.omega < IN_PHASE_MIN * n0:
        raise GaitshiftError(f"omega = {params.omega:g} is within {IN_PHASE_MIN - 1:.0%} of m/{len(model.leg_names)} = "
                             f"{n0:g}, where the in-phase stride slows without bound; analyse omega >= {IN_PHASE_MIN * n0:g}")


def in_phase_stability(model: ReducedModel, params: Any, rtol: float = 1e-10) -> InPhaseStability:
    """Floquet multipliers of the in-phase orbit from one period of the variational equations
    (solve_ivp DOP853; the Jacobian by central differences of the model's numpy rhs, not a formula).
    The trivial multiplier is the one whose eigenvector lies along the orbit (the same shift on every
    leg); each other one is named by the leg pattern its eigenvector's phases follow."""
    from scipy.integrate import solve_ivp

    _check_analysable(model, params)
    n_legs = len(model.leg_names)
    n = len(model.state_names)
    period = in_phase_period(model, params)
    x0 = np.zeros(n)

    def flow(_t: float, y: np.ndarray) -> np.ndarray:
        x, phi = y[:n], y[n:].reshape(n, n)
        jac = numerical_jacobian(lambda s: model.rhs(s, params), x)
        return np.concatenate([model.rhs(x, params), (jac @ phi).ravel()])

    sol = solve_ivp(flow, (0.0, period), np.concatenate([x0, np.eye(n).ravel()]), method="DOP853",
                    rtol=rtol, atol=1e-12)
    end = sol.y[:, -1]
    closure = end[:n] - x0
    closure[:n_legs] -= 2.0 * math.pi
    if not float(np.max(np.abs(closure))) < 1e-6:  # the period is exact: a miss is the integration's
        raise GaitshiftError(f"the in-phase orbit did not close after one period (off by {np.max(np.abs(closure)):g}); "
                             "use parameters of order 1")
    mu, vec = np.linalg.eig(end[n:].reshape(n, n))
    along = model.rhs(x0, params) / np.linalg.norm(model.rhs(x0, params))
    trivial = int(np.argmax(np.abs(along @ vec) / np.linalg.norm(vec, axis=0)))
    patterns = IN_PHASE_PATTERNS[model.legs]

    def pattern(v: np.ndarray) -> str:
        legs = v[:n_legs]
        share = {k: abs(np.vdot(a, legs)) ** 2 / (float(a @ a) * max(float(np.vdot(legs, legs).real), 1e-300))
                 for k, a in patterns.items()}
        best = max(share, key=share.get)
        return best if share[best] >= PATTERN_SHARE else "+".join(k for k in patterns if share[k] > 0.1)

    rest = sorted((i for i in range(n) if i != trivial), key=lambda i: -abs(mu[i]))
    return InPhaseStability(float(params.omega), period, tuple((complex(mu[i]), pattern(vec[:, i])) for i in rest))


@dataclass(frozen=True)
class InPhaseEdge:
    omega: float
    """The omega above which the in-phase orbit is stable up to the scan's top (NaN unless found)."""
    status: str
    """'edge' (found), 'unstable' (unstable at the top), 'stable' (stable all the way down to
    IN_PHASE_MIN N0) or 'no orbit' (none below the top: the legs stop there)."""
    grows_below: str | None = None
    """The pattern that grows 3 % below the edge (None where that is too close to N0 to analyse)."""


def in_phase_edge(model: ReducedModel, params: Any, hi: float = 10.0, step: float = 0.5,
                  tol: float = 1e-6) -> InPhaseEdge:
    """The omega above which the in-phase orbit is stable up to ``hi``: the highest sign change of
    the leading growth rate on a grid of ``step`` down from ``hi`` (to IN_PHASE_MIN N0), refined by
    Brent's method to ``tol``."""
    from scipy.optimize import brentq

    low = IN_PHASE_MIN * params.m / len(model.leg_names)

    def rate(omega: float) -> float:
        r = in_phase_stability(model, dataclasses.replace(params, omega=omega)).rate()
        if not math.isfinite(r):
            raise GaitshiftError(f"the in-phase orbit's growth rate at omega = {omega:g} is {r}: "
                                 "use parameters of order 1")
        return r

    if not hi > low:
        return InPhaseEdge(math.nan, "no orbit")
    above = hi
    if not rate(hi) < 0:
        return InPhaseEdge(math.nan, "unstable")
    w = hi - step
    while w > low and rate(w) < 0:
        above, w = w, w - step
    w = max(w, low)
    if rate(w) < 0:
        return InPhaseEdge(math.nan, "stable")
    edge = float(brentq(rate, w, above, xtol=tol))
    below = 0.97 * edge
    grows = (in_phase_stability(model, dataclasses.replace(params, omega=below)).leading_pattern
             if below >= low else None)
    return InPhaseEdge(edge, "edge", grows)


IN_PHASE_GAIT = {"quadruped": "pronk", "biped": "hop"}
"""What the in-phase orbit is called for each leg layout."""


def in_phase_simulated_growth(model: ReducedModel, params: Any, pattern: str, *, amplitude: float = 1e-6,
                              periods: int = 40) -> float:
    """Growth rate of a small ``pattern`` perturbation of the in-phase orbit, from the plain nonlinear
    equations (solve_ivp DOP853, rtol 1e-11; no Jacobian): the legs' deviation along the pattern read
    once a period, its log fitted from the second half of ``periods`` (after the pattern's slower
    multipliers have faded) or, for a fast growth, over the periods before the deviation reaches 1e-3
    (where it is still linear) or falls to 1e-6 of the start. The independent check of
    ``in_phase_stability`` where the pattern's leading multiplier is real: a complex one makes the
    once-a-period samples oscillate, and the fit is then only rough."""
    from scipy.integrate import solve_ivp

    n_legs = len(model.leg_names)
    period = in_phase_period(model, params)
    _check_analysable(model, params)
    d = np.array(IN_PHASE_PATTERNS[model.legs][pattern], dtype=float)  # a copy: the pattern is the model's A
    d /= np.linalg.norm(d)
    x0 = np.zeros(len(model.state_names))
    x0[:n_legs] = amplitude * d
    t_eval = period * np.arange(periods + 1)
    sol = solve_ivp(lambda t, s: model.rhs(s, params), (0.0, t_eval[-1]), x0, method="DOP853",
                    rtol=1e-11, atol=1e-15, t_eval=t_eval)
    dev = np.abs(sol.y[:n_legs].T @ d)  # the common shift along the orbit is orthogonal to d
    k = np.arange(periods + 1)
    # linear: below 1e-3, and for a fast decay above 1e-6 of the start (well clear of atol's floor)
    linear = np.cumprod((dev < 1e-3) & (dev > 1e-6 * amplitude)).astype(bool)
    fit = linear & (k >= min(periods // 2, max(2, int(np.count_nonzero(linear)) // 2)))
    if np.count_nonzero(fit) < 4:
        raise GaitshiftError(f"the {pattern} perturbation left the linear range within "
                             f"{np.count_nonzero(linear)} periods; use a smaller amplitude")
    return float(np.polyfit(t_eval[fit], np.log(dev[fit]), 1)[0])


# --- any locked gait: a periodic orbit found by shooting on a Poincare section ------------------
# The section is leg 1's phase crossing a multiple of 2 pi. A locked gait returns to the section
# once a stride with every other phase advanced by 2 pi, so its stride is a fixed point of the
# section's return map P; the eigenvalues of P's Jacobian are its non-trivial Floquet multipliers
# (the section removes the shift along the orbit).

GAIT_PHASES: dict[str, dict[str, tuple[float, ...]]] = {
    "quadruped": {"walk": (0.0, math.pi, 1.38 * math.pi, 0.36 * math.pi), "trot": (0.0, math.pi, math.pi, 0.0),
                  "bound": (0.0, 0.0, math.pi, math.pi), "pronk": (0.0, 0.0, 0.0, 0.0)},
    "biped": {"hop": (0.0, 0.0), "walk": (0.0, math.pi)},
}
"""Each gait's phases (leg order, rad) to start its orbit's search from: the classifier's templates
(analysis/gait.py; the models room does not import it), the walk's from Q1's relative phases."""
GAIT_STARTS: dict[str, dict[str, float]] = {"quadruped": {"walk": 0.6, "trot": 1.5, "bound": 3.0, "pronk": 5.0},
                                            "biped": {"walk": 1.5, "hop": 3.5}}
"""Where each gait of the source's parameters is followed from (Q2, Q3, Q6; B1): inside its band."""


@dataclass(frozen=True)
class GaitOrbit:
    omega: float
    n_legs: int
    state: tuple[float, ...]
    """The orbit's state where leg 1's phase is 0 (the other phases in [0, 2 pi) at the start)."""
    period: float
    multipliers: tuple[complex, ...]
    """The return map's eigenvalues, by decreasing modulus."""

    @property
    def stable(self) -> bool:
        return abs(self.multipliers[0]) < 1.0

    def relative_phases(self) -> tuple[float, ...]:
        """Each leg's phase lead over leg 1 at the section, in cycles [0, 1) (rounded to 12 digits
        first, so a phase of 0 less rounding reads 0, not 0.999...)."""
        return tuple(round(v / (2.0 * math.pi), 12) % 1.0 for v in self.state[:self.n_legs])


def _to_section(model: ReducedModel, params: Any, x0: np.ndarray, turns: int, rtol: float,
                what: str) -> tuple[np.ndarray, float]:
    """From x0 to where leg 1's phase reaches 2 pi ``turns`` (upward), every phase then reduced by
    that much: (state, time taken). A cap, not a bound, on the time: 50 unloaded strides (2 pi /
    omega each); a leg that takes longer is treated as stopped (gait_edge follows omega down to 0.05
    at the least)."""
    from scipy.integrate import solve_ivp

    level = 2.0 * math.pi * turns

    def crossing(_t: float, s: np.ndarray) -> float:
        return s[0] - level
    crossing.terminal, crossing.direction = True, 1.0
    sol = solve_ivp(lambda t, s: model.rhs(s, params), (0.0, 100.0 * math.pi / max(params.omega, 0.05)), x0,
                    method="DOP853", rtol=rtol, atol=1e-12, events=crossing)
    if not sol.t_events[0].size:
        raise GaitshiftError(f"leg 1 stops at omega = {params.omega:g}: {what}")
    end = sol.y_events[0][0].copy()
    end[:len(model.leg_names)] -= level
    return end, float(sol.t_events[0][0])


def _return_map(model: ReducedModel, params: Any, y: np.ndarray, rtol: float) -> tuple[np.ndarray, float]:
    """One stride from the section: the state on leg 1's next 2 pi crossing (phases reduced by 2 pi,
    leg 1's own dropped) and the time it took."""
    end, t = _to_section(model, params, np.concatenate([[0.0], y]), 1, rtol, "no orbit to follow")
    return end[1:], t


def gait_orbit(model: ReducedModel, params: Any, guess: np.ndarray, *, tol: float = 1e-10,
               rtol: float = 1e-11, max_iter: int = 20) -> GaitOrbit:
    """The locked gait's orbit nearest ``guess`` (a state with leg 1's phase 0) by Newton's method on
    the return map (its Jacobian by forward differences; the multipliers from central ones);
    GaitshiftError where it does not converge (no such orbit nearby: the gait is gone)."""
    n_legs = len(model.leg_names)
    y = np.asarray(guess, dtype=float)[1:].copy()
    y[:n_legs - 1] = np.mod(y[:n_legs - 1], 2.0 * math.pi)

    def step_map(v: np.ndarray) -> np.ndarray:
        return _return_map(model, params, v, rtol)[0]

    def forward_jacobian(y0: np.ndarray, py0: np.ndarray, h: float = 1e-6) -> np.ndarray:
        """Forward differences from P(y0) = py0: enough for Newton's steps, at half the strides of
        central ones (the multipliers get those, ``numerical_jacobian``)."""
        return np.stack([(step_map(y0 + h * e) - py0) / h for e in np.eye(y0.size)], axis=1)

    for _ in range(max_iter):
        py, period = _return_map(model, params, y, rtol)
        r = py - y
        if float(np.max(np.abs(r))) < tol:
            break
        jac = forward_jacobian(y, py)
        try:
            step = np.linalg.solve(jac - np.eye(y.size), -r)
        except np.linalg.LinAlgError:
            raise GaitshiftError(f"the return map is singular at omega = {params.omega:g}: the orbit folds here") from None
        y = y + step
    else:
        raise GaitshiftError(f"no orbit near the guess at omega = {params.omega:g} (Newton did not converge)")
    mu = np.linalg.eigvals(numerical_jacobian(step_map, y))
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return GaitOrbit(float(params.omega), n_legs, tuple(float(v) for v in np.concatenate([[0.0], y])), period,
                     tuple(complex(v) for v in mu))


def settled_guess(model: ReducedModel, params: Any, gait: str, settle: float = 200.0) -> np.ndarray:
    """A state on leg 1's section after ``settle`` model time from ``gait``'s phases (GAIT_PHASES),
    the trunk at rest: the start of the orbit's search."""
    from scipy.integrate import solve_ivp

    n_legs = len(model.leg_names)
    x0 = np.zeros(len(model.state_names))
    x0[:n_legs] = GAIT_PHASES[model.legs][gait]
    x = solve_ivp(lambda t, s: model.rhs(s, params), (0.0, settle), x0, method="DOP853", rtol=1e-9,
                  atol=1e-12).y[:, -1]
    return _to_section(model, params, x, math.ceil(x[0] / (2.0 * math.pi)), 1e-9, f"no {gait} to follow")[0]


JUMP = 0.15
"""Cycles a leg's section phase may move between two orbits followed in omega before the second
counts as another gait's. A walk's phases move 0.07 a cycle in 0.04 of omega as it merges into the
trot, so a whole step can exceed it; that is harmless, since the bisection then follows the branch
in steps that shrink to the tolerance, and only a jump that persists at those is another gait."""


@dataclass(frozen=True)
class GaitEdge:
    gait: str
    direction: str
    """'up' or 'down': which way omega was followed from the start."""
    omega: float
    """The last omega (to ``tol``) at which the orbit exists and is stable; NaN if it holds to the end."""
    reason: str
    """'unstable' (a multiplier leaves the unit circle), 'lost' (Newton finds no orbit: a fold) or
    'holds' (stable to the end of the range)."""
    leading: complex | None
    """The leading multiplier just past the edge (None where the orbit is lost or holds)."""


def start_orbit(model: ReducedModel, params: Any, gait: str, start: float) -> GaitOrbit:
    """``gait``'s orbit at ``start``, settled from its phases; GaitshiftError where there is no stable
    one there (for these parameters the gait is elsewhere, or nowhere)."""
    at = dataclasses.replace(params, omega=start)
    orbit = gait_orbit(model, at, settled_guess(model, at, gait))
    if not orbit.stable:
        raise GaitshiftError(f"no stable {gait} at omega = {start:g} to follow")
    return orbit


def gait_edge(model: ReducedModel, params: Any, gait: str, start: float, direction: str, *,
              step: float = 0.1, stop: float | None = None, tol: float = 1e-4,
              first: GaitOrbit | None = None) -> GaitEdge:
    """Follow ``gait``'s orbit from ``start`` (``first``, or settled there by ``start_orbit``) in
    ``direction`` in steps of ``step``, each orbit's search starting from the last, to where it
    turns unstable or is lost; the edge refined by bisection to ``tol``. ``stop``: the range's end
    (default 10 going up, 0.05 going down)."""
    if direction not in ("up", "down"):
        raise GaitshiftError(f"direction must be 'up' or 'down', got {direction!r}")
    sign = 1.0 if direction == "up" else -1.0
    end = stop if stop is not None else (10.0 if direction == "up" else 0.05)

    def at(omega: float, last: GaitOrbit | None, guess: np.ndarray) -> GaitOrbit | None:
        """The orbit at omega from guess; None where Newton finds none, or finds another gait's (a
        leg's section phase jumped by more than JUMP cycles from the last orbit's)."""
        try:
            orbit = gait_orbit(model, dataclasses.replace(params, omega=omega), guess)
        except GaitshiftError:
            return None
        if last is not None:
            jump = max(min(abs(a - b) % 1.0, 1.0 - abs(a - b) % 1.0)
                       for a, b in zip(orbit.relative_phases(), last.relative_phases()))
            if jump > JUMP:
                return None
        return orbit

    good, w = (first if first is not None else start_orbit(model, params, gait, start)), start
    while True:
        nxt = w + sign * step
        if (nxt - end) * sign > 0:
            return GaitEdge(gait, direction, math.nan, "holds", None)
        orbit = at(nxt, good, np.asarray(good.state))
        if orbit is None or not orbit.stable:
            break
        good, w = orbit, nxt
    lo, hi = w, nxt  # stable at lo, not at hi (in the sweep's sense)
    bad = orbit
    while abs(hi - lo) > tol:
        mid = 0.5 * (lo + hi)
        orbit = at(mid, good, np.asarray(good.state))
        if orbit is not None and orbit.stable:
            good, lo = orbit, mid
        else:
            bad, hi = orbit, mid
    return GaitEdge(gait, direction, lo, "lost" if bad is None else "unstable", None if bad is None else bad.multipliers[0])


def gait_side(model_name: str, params: Any, gait: str, start: float, direction: str,
              tol: float = 1e-3) -> GaitEdge | str:
    """One side of ``gait``'s stable range: its orbit settled at ``start`` (``start_orbit``) and
    followed in ``direction`` (``gait_edge``); the reason as text where there is no stable orbit at
    ``start`` to follow. Takes the model by name, so that a worker process can run it."""
    model = get_model(model_name)
    try:
        first = start_orbit(model, params, gait, start)
    except GaitshiftError as exc:
        return str(exc)
    return gait_edge(model, params, gait, start, direction, tol=tol, first=first)
