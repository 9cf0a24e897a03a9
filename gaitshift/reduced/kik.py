"""KIK biped model (no CPG), Eq. (7)-(10) of the source (spec section 3).

X: lateral hip position; Y1, Y2: fore-aft positions of the left and right legs; Y: distance.
g(theta) = -b sin(2 theta) for pi/2 < theta < pi, else 0: a leg's push while it is in contact.

The source gives theta_i no equation. gaitshift reads it from the body's own state
(``phase_source``):

- ``"hip"`` (default): the hip-sway phase. phi = atan2(-X' / Omega, X) with Omega = sqrt(k_x) is the
  angle of the sway in its phase plane (X = r cos phi, X' = -Omega r sin phi, phi grows with time);
  theta_1 = phi + delta and theta_2 = theta_1 + pi, with the offset delta = ``phase_offset``. The
  default delta = -3 pi/4 centres each leg's push window (theta in (pi/2, pi), peak push at 3 pi/4)
  on the instant the hip crosses the midline at its peak speed towards the other side (phi = 3 pi/2
  for leg 1, X' > 0): every push is in phase with the sway velocity, so the sway is self-excited and
  sustained, and leg 2 mirrors leg 1 half a cycle later.
- ``"leg"``: each leg's own oscillation, phi_i = atan2(-Y_i' / Omega_y, Y_i), Omega_y = sqrt(k_y), with
  the same offset. Kept as the alternative the spec asks to try (see reproduce's K1 row).

``gaitshift reproduce`` maps K2 (where v(k) peaks) over the whole family: both sources, offsets
over a full turn (``reproduce.K2_OFFSETS``). Offsets whose pushes work against the sway velocity
decay to rest.

g is evaluated without trigonometry: with (u, w) = (cos phi, sin phi) and (cos delta, sin delta)
fixed per run, cos theta_1 = u cos delta - w sin delta and sin theta_1 = u sin delta + w cos delta;
g(theta_1) = -2 b sin theta_1 cos theta_1 while cos theta_1 < 0 < sin theta_1 (theta_1 in
(pi/2, pi)), and g(theta_2) is the same product while sin theta_1 < 0 < cos theta_1. At the origin
of the phase plane (no sway) the phase is undefined and g = 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEG_NAMES: tuple[str, ...] = ("L", "R")
STATE_NAMES: tuple[str, ...] = ("X", "X_dot", "Y_1", "Y_1_dot", "Y_2", "Y_2_dot", "Y")
PHASE_SOURCES = ("hip", "leg")


@dataclass(frozen=True)
class KIKParams:
    """Parameters of Eq. (7)-(10); defaults are the source's values."""

    m: float = 2.0
    """Body mass (damping of the leg modes, weight of each leg's push in Eq. 10)."""
    a: float = 1.0
    """Coupling of hip sway into each leg's damping."""
    b: float = 1.0
    """Amplitude of a leg's push g(theta)."""
    k_x: float = 1.3
    """Stiffness of the hip sway."""
    k_y: float = 1.3
    """Stiffness of each leg's fore-aft spring."""
    phase_source: str = "hip"
    """Where theta_i is read from: 'hip' (sway phase plane) or 'leg' (each leg's own)."""
    phase_offset: float = -0.75 * np.pi
    """delta (rad): theta_1 = phi + delta (see the module docstring)."""


def _push(u: float, w: float, p: KIKParams) -> tuple[float, float]:
    """g(theta_1), g(theta_2) for theta_1 = phi + delta, theta_2 = theta_1 + pi, (u, w) = (cos, sin) phi."""
    c = u * np.cos(p.phase_offset) - w * np.sin(p.phase_offset)
    s = u * np.sin(p.phase_offset) + w * np.cos(p.phase_offset)
    g = -2.0 * p.b * s * c
    return (g if c < 0.0 < s else 0.0), (g if s < 0.0 < c else 0.0)


def _unit(x: float, v: float, omega: float) -> tuple[float, float]:
    r = np.hypot(x, v / omega)
    if r == 0.0:
        return 0.0, 0.0
    return x / r, -v / (omega * r)


def pushes(state: np.ndarray, p: KIKParams) -> tuple[float, float]:
    """g(theta_1), g(theta_2) at a state, with theta_i from ``p.phase_source``."""
    if p.phase_source == "hip":
        u, w = _unit(state[0], state[1], np.sqrt(p.k_x))
        return _push(u, w, p)
    u1, w1 = _unit(state[2], state[3], np.sqrt(p.k_y))
    u2, w2 = _unit(state[4], state[5], np.sqrt(p.k_y))
    # each leg's own phase: leg i pushes in its own window (w_i < -|u_i|)
    return _push(u1, w1, p)[0], _push(u2, w2, p)[0]


def phases(X: np.ndarray, X_dot: np.ndarray, p: KIKParams) -> np.ndarray:
    """Unwrapped hip-sway phases theta_1, theta_2 (time, 2) from sampled X, X'."""
    phi = np.unwrap(np.arctan2(-np.asarray(X_dot) / np.sqrt(p.k_x), np.asarray(X)))
    theta_1 = phi + p.phase_offset
    return np.stack([theta_1, theta_1 + np.pi], axis=-1)


def leg_phases(Y: np.ndarray, Y_dot: np.ndarray, p: KIKParams) -> np.ndarray:
    """Unwrapped leg-own phases theta_i = atan2(-Y_i'/Omega_y, Y_i) + delta; Y, Y_dot are (time, 2)."""
    phi = np.unwrap(np.arctan2(-np.asarray(Y_dot) / np.sqrt(p.k_y), np.asarray(Y)), axis=0)
    return phi + p.phase_offset


def rhs(state: np.ndarray, p: KIKParams) -> np.ndarray:
    """Right-hand side of Eq. (7)-(10): plain numpy, the reference for tests."""
    X, vX, Y1, vY1, Y2, vY2, _ = state
    g1, g2 = pushes(state, p)
    return np.array([
        vX, -vX - p.k_x * X + g1 - g2,
        vY1, -(p.m + p.a * X) * vY1 - p.k_y * Y1 + g1,
        vY2, -(p.m - p.a * X) * vY2 - p.k_y * Y2 + g2,
        (p.m + X) * vY1 * g1 + (p.m - X) * vY2 * g2,
    ])
