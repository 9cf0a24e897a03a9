"""Gait classification from footfall events, shared by the reduced and the embodied models.

A gait is read from the *stance onsets* of each leg (for a phase oscillator: theta entering the
stance half sin(theta) < 0, i.e. crossing pi mod 2 pi upward; for a body: a foot's touchdown).

Relative phase of leg j against the reference leg r (the standard estimator of gait analysis): the
reference leg's phase runs continuously, phi_r(t) = k + (t - r_k) / (r_k+1 - r_k) cycles between its
onsets r_k, r_k+1; every onset of leg j inside the reference's span is counted once, at phi_r of its
time. The circular mean of those phases is the relative phase and their mean resultant length the
*locking* (1 = the same phase at every onset). Unlike "the first onset of j in each reference
stride", this does not miscount strides when leg j lands in phase with the reference leg and the
landing order jitters (a trot's RH, a bound's RF, a pronk, a hop).

Phases are cycles in [0, 1) everywhere (``wrap_phase``); printed values are rounded before
wrapping, so 0.998 prints as 0.00, never 1.00.

Classification (thresholds documented in README, "Definitions"):
- ``stand``: no leg completes a stride in the window (fewer than 2 onsets on every leg).
- ``other``: some legs step and some do not, or a leg is not 1:1 locked to the reference
  (locking < ``LOCKING_MIN`` or onset counts differing by more than one), or no pattern below fits.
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
STORED_DIGITS = 4
"""Relative phases in tables and metrics are rounded to 1e-4 cycle (far below what the sampling
resolves) and wrapped after rounding, so 0.99998 is stored as 0.0, as it prints."""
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

    Linear interpolation between samples; a phase that wobbles back across a level and forward
    again enters that stance once (a crossing counts only above every cycle reached before).
    """
    t = np.asarray(t, dtype=float)
    theta = np.asarray(theta, dtype=float)
    cycle = np.floor((theta - np.pi) / (2.0 * np.pi))
    idx = np.nonzero(cycle[1:] > np.fmax.accumulate(cycle)[:-1])[0]  # (fmax: a NaN sample hides no later onset)
    level = np.pi + 2.0 * np.pi * cycle[idx + 1]
    frac = (level - theta[idx]) / (theta[idx + 1] - theta[idx])
    return t[idx] + frac * (t[idx + 1] - t[idx])


CONTACT_MIN_RUN_S = 0.03
"""Contact and air runs shorter than this (s) are numerical chatter and are merged."""
AIR_MIN_STRIDE = 0.1
CONTACT_MIN_STRIDE = 0.2
"""Footfalls from a body's contact signal, in units of the stride period. A foot bounces on
touchdown and scuffs in swing; without debouncing a stride gave up to ~5 touchdowns. Air gaps
shorter than ``AIR_MIN_STRIDE`` and contact blips shorter than ``CONTACT_MIN_STRIDE`` (each at
least ``CONTACT_MIN_RUN_S``) are merged into their surroundings. The air threshold is the shortest
aerial phase that counts as a hop (both feet off for >= 10 % of the cycle): a longer one (0.2 stride,
used before) hid hops and pronks whose flight is 10-20 % of the stride. The same debounced signal
gives the touchdowns, the duty factors and the flight fraction."""


def debounce(flags: np.ndarray, min_air: int, min_contact: int) -> np.ndarray:
    """Fill interior air gaps shorter than ``min_air`` samples, then drop interior contact blips
    shorter than ``min_contact`` samples, in each column of a boolean (time, legs) array."""
    out = np.array(flags, dtype=bool, copy=True)
    for value, min_run in ((False, min_air), (True, min_contact)):
        if min_run <= 1:
            continue
        for j in range(out.shape[1]):
            col = out[:, j]
            edges = np.flatnonzero(np.diff(col.astype(np.int8))) + 1
            starts = np.concatenate([[0], edges])
            ends = np.concatenate([edges, [col.size]])
            for a, b in zip(starts, ends):
                # interior runs only: the window's ends are not known to be short
                if col[a] == value and b - a < min_run and a > 0 and b < col.size:
                    col[a:b] = not value
    return out


def footfall_contacts(contact: np.ndarray, dt: float, stride_period: float) -> np.ndarray:
    """A body's raw (time, legs) contact flags debounced at the stride-scaled thresholds above."""
    def samples(fraction: float) -> int:
        return int(round(max(CONTACT_MIN_RUN_S, fraction * stride_period) / dt))
    return debounce(contact, samples(AIR_MIN_STRIDE), samples(CONTACT_MIN_STRIDE))


def touchdowns(t: np.ndarray, in_contact: np.ndarray) -> np.ndarray:
    """Times of a foot's touchdowns: rising edges of a boolean contact signal."""
    c = np.asarray(in_contact, dtype=bool)
    idx = np.nonzero(c[1:] & ~c[:-1])[0] + 1
    return np.asarray(t, dtype=float)[idx]


def relative_phases(onsets: Sequence[np.ndarray], reference: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Relative phase (cycles, [0, 1)) and locking of each leg's onsets against the reference leg's
    continuous phase, interpolated linearly between its onsets; NaN and 0 where a leg has no onset
    inside the reference's span."""
    ref = np.asarray(onsets[reference], dtype=float)
    n = len(onsets)
    phase = np.full(n, np.nan)
    locking = np.zeros(n)
    if ref.size < MIN_ONSETS:
        return phase, locking
    for j, ev in enumerate(onsets):
        ev = np.asarray(ev, dtype=float)
        ev = ev[(ev >= ref[0]) & (ev < ref[-1])]
        if ev.size == 0:
            continue
        k = np.searchsorted(ref, ev, side="right") - 1
        frac = (ev - ref[k]) / (ref[k + 1] - ref[k])
        z = np.exp(2j * np.pi * frac).mean()
        phase[j] = wrap_phase(np.angle(z) / (2.0 * np.pi))
        locking[j] = abs(z)
    return phase, locking


def wrap_phase(x: np.ndarray | float, digits: int | None = None) -> np.ndarray | float:
    """A phase in cycles wrapped to [0, 1), the one convention of every output. With ``digits`` it is
    rounded first, so a value that would print as 1.00 prints as 0.00."""
    x = np.asarray(x, dtype=float)
    out = np.mod(x if digits is None else np.round(x, digits), 1.0)
    if digits is not None:
        out = np.round(out, digits)  # the mod's float noise (1.2346 % 1 = 0.23460000000000003)
    out = np.where(out >= 1.0, 0.0, out)  # -1e-17 % 1.0 == 1.0 in floating point
    return float(out) if out.ndim == 0 else out


def format_phase(x: float, digits: int = 2) -> str:
    """A phase as the outputs print it: '0.50', '0.00' (never '1.00'), 'nan' where undefined."""
    return "nan" if not np.isfinite(x) else f"{wrap_phase(x, digits):.{digits}f}"


def circular_distance(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Distance in cycles between phases on the unit circle, in [0, 0.5]."""
    d = np.abs((np.asarray(a) - np.asarray(b)) % 1.0)
    return np.minimum(d, 1.0 - d)


def classify(onsets: Sequence[np.ndarray], legs: str = "quadruped") -> GaitClass:
    """Classify a gait from each leg's stance onsets (see the module docstring for the rules); the
    templates are relative phases against leg 0, the reference leg."""
    if legs not in TEMPLATES:
        raise ValueError(f"unknown leg layout {legs!r}; valid: {', '.join(TEMPLATES)}")
    templates = TEMPLATES[legs]
    n_legs = len(next(iter(templates.values())))
    if len(onsets) != n_legs:
        raise ValueError(f"{legs} needs onsets for {n_legs} legs, got {len(onsets)}")
    counts = np.array([len(o) for o in onsets])
    phase, locking = relative_phases(onsets, 0)
    if np.all(counts < MIN_ONSETS):
        return GaitClass("stand", phase, locking, counts)
    if np.any(counts < MIN_ONSETS) or np.any(locking < LOCKING_MIN) \
            or np.any(np.abs(counts - counts[0]) > 1):
        return GaitClass("other", phase, locking, counts)
    rel = wrap_phase(phase - phase[0])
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
