"""Quadruped CPG model, Eq. (1)-(2) of the source (spec section 1).

Four phase oscillators with load feedback, driven through three damped trunk "springs"
(g_x lateral, g_y fore-aft, psi hip twist) that the legs force with sin(theta_i).

Legs: 1 = LF, 2 = RF, 3 = LH, 4 = RH (indices 0..3 here). A leg is in stance while
sin(theta) < 0 and in swing while sin(theta) > 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEG_NAMES: tuple[str, ...] = ("LF", "RF", "LH", "RH")

# Load-shift coefficients of Eq. (1): g_x > 0 loads the right legs, g_y > 0 the fore legs,
# psi > 0 the LF-RH diagonal.
A_X = np.array([-1.0, 1.0, -1.0, 1.0])
A_Y = np.array([1.0, 1.0, -1.0, -1.0])
A_PSI = np.array([1.0, -1.0, -1.0, 1.0])

# Eq. (2): a leg in swing (sin > 0) pushes each mode against that leg's own load coefficient,
# so the other legs take its load. (The source's forcing signs equal -A for every mode.)
FORCING_X = -A_X
FORCING_Y = -A_Y
FORCING_PSI = -A_PSI
for _a in (A_X, A_Y, A_PSI, FORCING_X, FORCING_Y, FORCING_PSI):
    _a.flags.writeable = False  # the model's constants: an in-place edit elsewhere would change the model
del _a

STATE_NAMES: tuple[str, ...] = (
    "theta_1", "theta_2", "theta_3", "theta_4",
    "g_x", "g_x_dot", "g_y", "g_y_dot", "psi", "psi_dot",
)


@dataclass(frozen=True)
class QuadrupedParams:
    """Parameters of Eq. (1)-(2); defaults are the source's values."""

    omega: float = 1.5
    """Intrinsic joint speed (inverse model time)."""
    m: float = 2.0
    """Body mass; each leg carries m/4 at rest."""
    gamma_x: float = 3.0
    """Damping of the lateral mode g_x."""
    gamma_y: float = 4.0
    """Damping of the fore-aft mode g_y."""
    gamma_psi: float = 2.0
    """Damping of the hip-twist mode psi."""
    k_x: float = 4.0
    """Stiffness of the lateral mode."""
    k_y: float = 16.0
    """Stiffness of the fore-aft mode."""
    k_psi: float = 4.0
    """Stiffness of the hip-twist mode."""


def loads(state: np.ndarray, p: QuadrupedParams) -> np.ndarray:
    """Leg loads N_i = m/4 + A_ix g_x + A_iy g_y + A_ipsi psi."""
    g_x, g_y, psi = state[4], state[6], state[8]
    return p.m / 4.0 + A_X * g_x + A_Y * g_y + A_PSI * psi


def rhs(state: np.ndarray, p: QuadrupedParams) -> np.ndarray:
    """Right-hand side of Eq. (1)-(2): plain numpy, the reference for tests and Jacobians."""
    theta = state[:4]
    g_x, v_x, g_y, v_y, psi, v_psi = state[4:10]
    s = np.sin(theta)
    dtheta = p.omega - loads(state, p) * np.cos(theta)
    return np.concatenate([
        dtheta,
        [v_x, -p.gamma_x * v_x - p.k_x * g_x + FORCING_X @ s,
         v_y, -p.gamma_y * v_y - p.k_y * g_y + FORCING_Y @ s,
         v_psi, -p.gamma_psi * v_psi - p.k_psi * psi + FORCING_PSI @ s],
    ])
