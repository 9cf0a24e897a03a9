"""Gait classification from footfall events, shared by the reduced and the embodied models.

A gait is read from the *stance onsets* of each leg (for a phase oscillator: theta entering the
stance half sin(theta) < 0, i.e. crossing pi mod 2 pi upward; for a body: a foot's touchdown).
Relative phase of leg j against the reference leg r: for each reference stride [r_k, r_k+1), the
first onset of leg j in it gives (t_j - r_k) / (r_k+1 - r_k) cycles; the circular mean over strides
is the relative phase and the mean resultant length its *locking* (1 = fixed phase every stride).

Classification (thresholds documented in README, "Definitions"):
- ``stand``: no leg completes a stride in the window (fewer than 2 onsets on every leg).
- ``other``: some legs step and some do not, or a leg is not 1:1 locked to the reference
  (locking < ``LOCKING_MIN`` or a stride-count mismatch), or no pattern below fits.
- a template gait when every leg's relative phase is within ``PHASE_TOLERANCE`` cycles of that
  template's offset (circular distance);
- quadruped ``walk``: locked, and no two legs within ``PHASE_TOLERANCE`` of each other
  (each leg at its own phase, the source's description).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

PHASE_TOLERANCE = 0.1
"""Largest circular distance (cycles, 0.1 = 36 degrees) from a template that still counts as that gait."""
LOCKING_MIN = 0.9
"""Smallest mean resultant length of a leg's relative phase that counts as phase-locked."""
MIN_ONSETS = 2
"""A leg steps when it has at least this many stance onsets (one whole stride) in the window."""

# Relative phase (cycles) of each leg against leg 0, in the order of the model's LEG_NAMES.
QUADRUPED_TEMPLATES: dict[str, tuple[float, ...]] = {
    #        LF   RF   LH   RH
    "trot": (0.0, 0.5, 0.5, 0.0),
    "pace": (0.0, 0.5, 0.0, 0.5),
    "bound": (0.0, 0.0, 0.5, 0.5),
    "pronk": (0.0, 0.0, 0.0, 0.0),
}
BIPED_TEMPLATES: dict[str, tuple[float, ...]] = {
    #        L    R
    "walk": (0.0, 0.5),
    "hop": (0.0, 0.0),
}
TEMPLATES = {"quadruped": QUADRUPED_TEMPLATES, "biped": BIPED_TEMPLATES}

SOURCE_NAMES = {"bound": "gallop", "hop": "both legs together"}
"""The source's word where it differs from the field's ("gallop" is, by its description, a bound)."""



def display_name(gait: str) -> str:
    """The gait's name with the source's name beside it where they differ: 'bound (gallop)'."""
    return f"{gait} ({SOURCE_NAMES[gait]})" if gait in SOURCE_NAMES else gait


@dataclass(frozen=True)
class GaitClass:
    gait: str
    relative_phase: np.ndarray
    """Cycles in [0, 1) against the reference leg (NaN where a leg does not step)."""
    locking: np.ndarray
    """Mean resultant length per leg (1 for the reference leg)."""
    onset_counts: np.ndarray


def stance_onsets(t: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Times at which an unwrapped phase theta(t) enters stance: crosses pi + 2 pi n upward.

    Linear interpolation between samples; backward crossings are not counted.
    """
    t = np.asarray(t, dtype=float)
    theta = np.asarray(theta, dtype=float)
    cycle = np.floor((theta - np.pi) / (2.0 * np.pi))
    idx = np.nonzero(cycle[1:] > cycle[:-1])[0]
    level = np.pi + 2.0 * np.pi * cycle[idx + 1]
    frac = (level - theta[idx]) / (theta[idx + 1] - theta[idx])
    return t[idx] + frac * (t[idx + 1] - t[idx])


def touchdowns(t: np.ndarray, in_contact: np.ndarray) -> np.ndarray:
    """Times of a foot's touchdowns: rising edges of a boolean contact signal."""
    c = np.asarray(in_contact, dtype=bool)
    idx = np.nonzero(c[1:] & ~c[:-1])[0] + 1
    return np.asarray(t, dtype=float)[idx]


def relative_phases(onsets: Sequence[np.ndarray], reference: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Relative phase (cycles) and locking of each leg's onsets against the reference leg's strides."""
    ref = np.asarray(onsets[reference], dtype=float)
    n = len(onsets)
    phase = np.full(n, np.nan)
    locking = np.zeros(n)
    if ref.size < MIN_ONSETS:
        return phase, locking
    starts, ends = ref[:-1], ref[1:]
    for j, ev in enumerate(onsets):
        ev = np.asarray(ev, dtype=float)
        if ev.size == 0:
            continue
        # first onset of leg j at or after each reference stride start
        k = np.searchsorted(ev, starts, side="left")
        ok = k < ev.size
        k, s, e = k[ok], starts[ok], ends[ok]
        inside = ev[k] < e
        if not np.any(inside):
            continue
        frac = (ev[k[inside]] - s[inside]) / (e[inside] - s[inside])
        z = np.exp(2j * np.pi * frac)
        # strides with no onset of leg j count as a break of the 1:1 lock
        resultant = np.abs(z.sum()) / s.size
        phase[j] = (np.angle(z.mean()) / (2.0 * np.pi)) % 1.0
        locking[j] = resultant
    return phase, locking


def circular_distance(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Distance in cycles between phases on the unit circle, in [0, 0.5]."""
    d = np.abs((np.asarray(a) - np.asarray(b)) % 1.0)
    return np.minimum(d, 1.0 - d)


def classify(onsets: Sequence[np.ndarray], legs: str = "quadruped", reference: int = 0) -> GaitClass:
    """Classify a gait from each leg's stance onsets (see the module docstring for the rules)."""
    if legs not in TEMPLATES:
        raise ValueError(f"unknown leg layout {legs!r}; valid: {', '.join(TEMPLATES)}")
    templates = TEMPLATES[legs]
    n_legs = len(next(iter(templates.values())))
    if len(onsets) != n_legs:
        raise ValueError(f"{legs} needs onsets for {n_legs} legs, got {len(onsets)}")
    counts = np.array([len(o) for o in onsets])
    phase, locking = relative_phases(onsets, reference)
    if np.all(counts < MIN_ONSETS):
        return GaitClass("stand", phase, locking, counts)
    if np.any(counts < MIN_ONSETS) or np.any(locking < LOCKING_MIN) \
            or np.any(np.abs(counts - counts[reference]) > 1):
        return GaitClass("other", phase, locking, counts)
    rel = (phase - phase[reference]) % 1.0
    best, best_d = "other", np.inf
    for name, offsets in templates.items():
        d = float(np.max(circular_distance(rel, np.asarray(offsets))))
        if d <= PHASE_TOLERANCE and d < best_d:
            best, best_d = name, d
    if best == "other" and legs == "quadruped":
        pair = circular_distance(rel[:, None], rel[None, :])
        if np.all(pair[np.triu_indices(n_legs, 1)] > PHASE_TOLERANCE):
            best = "walk"
    return GaitClass(best, rel, locking, counts)
