"""Step metrics shared by the reduced and the embodied models."""
from __future__ import annotations

import numpy as np


def in_stance(theta: np.ndarray) -> np.ndarray:
    """A leg is in stance while sin(theta) < 0 (the load-feedback convention, spec section 1)."""
    return np.sin(theta) < 0.0


def duty_factor(stance: np.ndarray) -> np.ndarray:
    """Fraction of samples in stance, per leg; ``stance`` is (time, legs) boolean."""
    return np.asarray(stance, dtype=float).mean(axis=0)


def stride_frequency(t: np.ndarray, theta: np.ndarray) -> float:
    """Strides per unit time, mean over legs, from the phase advance over the window.

    ``theta`` is (time, legs) and unwrapped. Zero at standstill.
    """
    theta = np.asarray(theta, dtype=float)
    span = float(t[-1] - t[0])
    if span <= 0:
        return 0.0
    return float(np.mean(theta[-1] - theta[0]) / (2.0 * np.pi * span))


def stride_frequency_from_onsets(onsets: list[np.ndarray]) -> float:
    """Strides per unit time from event times: mean over legs of (n - 1) / (last - first).

    A leg with fewer than two events contributes 0, so a standing body has frequency 0.
    """
    rates = [(len(o) - 1) / (o[-1] - o[0]) if len(o) >= 2 and o[-1] > o[0] else 0.0 for o in onsets]
    return float(np.mean(rates)) if rates else 0.0
