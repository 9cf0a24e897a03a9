"""Biped CPG model, Eq. (3)-(5) of the source (spec section 2).

Two phase oscillators (1 = left, 2 = right) loaded through one lateral trunk mode g_x:
g_x > 0 shifts load onto the right leg. Stance while sin(theta) < 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEG_NAMES: tuple[str, ...] = ("L", "R")
A_X = np.array([-1.0, 1.0])
"""Load-shift coefficient of g_x on each leg (N_1 = m/2 - g_x, N_2 = m/2 + g_x)."""
FORCING_X = -A_X
"""Eq. (5): a leg in swing pushes g_x away from itself (+sin theta_1 - sin theta_2)."""
A_X.flags.writeable = FORCING_X.flags.writeable = False  # the model's constants (as the quadruped's)

STATE_NAMES: tuple[str, ...] = ("theta_1", "theta_2", "g_x", "g_x_dot")


@dataclass(frozen=True)
class BipedParams:
    """Parameters of Eq. (3)-(5); defaults are the source's values."""

    omega: float = 1.5
    """Intrinsic joint speed (inverse model time)."""
    m: float = 2.0
    """Body mass; each leg carries m/2 at rest."""
    gamma_x: float = 1.0
    """Damping of the lateral mode."""
    k_x: float = 4.0
    """Stiffness of the lateral mode."""


def loads(state: np.ndarray, p: BipedParams) -> np.ndarray:
    """Leg loads N_1 = m/2 - g_x, N_2 = m/2 + g_x."""
    return p.m / 2.0 + A_X * state[2]


def rhs(state: np.ndarray, p: BipedParams) -> np.ndarray:
    """Right-hand side of Eq. (3)-(5): plain numpy, the reference for tests and Jacobians."""
    theta = state[:2]
    g_x, v_x = state[2], state[3]
    dtheta = p.omega - loads(state, p) * np.cos(theta)
    return np.array([dtheta[0], dtheta[1], v_x,
                     -p.gamma_x * v_x - p.k_x * g_x + FORCING_X @ np.sin(theta)])
