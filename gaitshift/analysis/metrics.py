"""Step metrics shared by the reduced and the embodied models.

Every mean is taken over a *whole number of strides* of the reference leg (``stride_window``): from
its first to its last stance onset inside the measured window. A fixed window holds a fraction of a
stride that depends on where it starts, and a periodic gait's mean then jitters from point to point
of a sweep (the KIK model's v(k) changed direction 17 times over 28 points that way). Means of
sampled signals integrate the trapezoid between samples and interpolate at the window's ends, so
they do not depend on how the window falls on the sample grid either.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def in_stance(theta: np.ndarray) -> np.ndarray:
    """A leg is in stance while sin(theta) < 0 (the load-feedback convention, spec section 1)."""
    return np.sin(theta) < 0.0


def stride_window(reference_onsets: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """(first, last) stance onset of the reference leg: a whole number of its strides.

    The whole window (t0, t1) where the reference leg completes no stride (a standing body, or a
    reference leg that does not step), so standstill means stay means over the window.
    """
    ons = np.asarray(reference_onsets, dtype=float)
    ons = ons[(ons >= t0) & (ons <= t1)]
    if ons.size < 2:
        return float(t0), float(t1)
    return float(ons[0]), float(ons[-1])


def at(t: np.ndarray, y: np.ndarray, x: float) -> np.ndarray:
    """y (time, ...) linearly interpolated at time x."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    k = int(np.clip(np.searchsorted(t, x, side="right") - 1, 0, t.size - 2))
    w = (x - t[k]) / (t[k + 1] - t[k])
    return (1.0 - w) * y[k] + w * y[k + 1]


def cumulative(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Cumulative trapezoid integral of y (time, ...) along time, 0 at t[0]."""
    y = np.asarray(y, dtype=float)
    dt = np.diff(np.asarray(t, dtype=float)).reshape((-1,) + (1,) * (y.ndim - 1))
    return np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(0.5 * dt * (y[1:] + y[:-1]), axis=0)])


def increment_mean(t: np.ndarray, c: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """(c(b) - c(a)) / (b - a) for a sampled running integral c: the mean of its integrand over [a, b]."""
    a, b = window
    if b <= a:
        return np.zeros(np.shape(c)[1:])
    return (at(t, c, b) - at(t, c, a)) / (b - a)


def window_mean(t: np.ndarray, y: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """Time mean of a sampled signal y (time, ...) over window = (a, b)."""
    return increment_mean(t, cumulative(t, y), window)


def duty_factor(t: np.ndarray, stance: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """Fraction of the window in stance, per leg; ``stance`` is (time, legs) boolean."""
    return window_mean(t, np.asarray(stance, dtype=float), window)


def flight_fraction(t: np.ndarray, stance: np.ndarray, window: tuple[float, float]) -> float:
    """Fraction of the window with no leg in stance (an aerial phase), one definition for the CPG
    phases (stance = sin theta < 0) and for a body's foot contacts."""
    airborne = ~np.any(np.asarray(stance, dtype=bool), axis=1)
    return float(window_mean(t, airborne.astype(float), window))


def stride_frequency(t: np.ndarray, theta: np.ndarray, window: tuple[float, float]) -> float:
    """Strides per unit time, mean over legs, from the phase advance over the window.

    ``theta`` is (time, legs) and unwrapped. Zero at standstill.
    """
    a, b = window
    if b <= a:
        return 0.0
    advance = at(t, theta, b) - at(t, theta, a)
    return float(np.mean(advance) / (2.0 * np.pi * (b - a)))


def stride_frequency_from_onsets(onsets: Sequence[np.ndarray]) -> float:
    """Strides per unit time from event times: mean over legs of (n - 1) / (last - first).

    A leg with fewer than two events contributes 0, so a standing body has frequency 0. (Event
    times bound whole strides by construction.)
    """
    rates = [(len(o) - 1) / (o[-1] - o[0]) if len(o) >= 2 and o[-1] > o[0] else 0.0 for o in onsets]
    return float(np.mean(rates)) if rates else 0.0


def swing_clearance(t: np.ndarray, in_contact: np.ndarray, height: np.ndarray,
                    window: tuple[float, float]) -> np.ndarray:
    """Per leg: the median over its swings of the highest its sole rose in each (m), from
    (time, legs) contact flags and sole heights. A swing is a whole air run (liftoff to
    touchdown) inside the window; a leg with none gets NaN (it never lifted, or never landed)."""
    t = np.asarray(t, dtype=float)
    c = np.asarray(in_contact, dtype=bool)
    h = np.asarray(height, dtype=float)
    inside = (t >= window[0]) & (t <= window[1])
    out = np.full(c.shape[1], np.nan)
    for j in range(c.shape[1]):
        col = c[:, j]
        edges = np.flatnonzero(np.diff(col.astype(np.int8))) + 1
        peaks = [float(np.max(h[a:b, j])) for a, b in zip(edges[:-1], edges[1:])
                 if not col[a] and inside[a] and inside[b - 1]]
        if peaks:
            out[j] = float(np.median(peaks))
    return out


def contact_in_stance(t: np.ndarray, in_contact: np.ndarray, stance: np.ndarray,
                      window: tuple[float, float]) -> np.ndarray:
    """Per leg: of the time its foot is on the ground in the window, the fraction during which its
    phase is in stance (sin theta < 0), from (time, legs) flags; NaN for a foot that is never down.
    1: the foot is down only in its phase's stance (a short, ballistic contact inside it as well);
    a foot unrelated to its phase gives the stance duty (0.5 for a foot that never lifts, with the
    phase's half-cycle stance); below 0.5: inverted, the foot down while its phase swings. A gait
    read from touchdowns can be the CPG's gait with every foot inverted, since relative phases do not
    see a common half-cycle shift."""
    c = np.asarray(in_contact, dtype=bool)
    down = window_mean(t, c.astype(float), window)
    both = window_mean(t, (c & np.asarray(stance, dtype=bool)).astype(float), window)
    return np.divide(both, down, out=np.full_like(down, np.nan), where=down > 0)


LOCKED_LANDINGS = 0.5
"""Mean resultant length of a foot's landing phases (in its own leg's strides) above which its
landings sit near one phase, so its strides can be cut half a stride from them
(``touchdowns_per_stride``): 0.5 is landings spread evenly over +-0.3 of a cycle, still clear of
cuts +-0.5 away; a foot drifting through its phases (9 landings in 10 strides) gives about 0."""


def _cycles(onsets: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Times as a leg's continuous phase in cycles: k at its k-th onset, linear between onsets and
    carried on past the first and the last at those strides' rates."""
    k = np.arange(onsets.size, dtype=float)
    return np.where(t < onsets[0], (t - onsets[0]) / (onsets[1] - onsets[0]),
                    np.where(t > onsets[-1], k[-1] + (t - onsets[-1]) / (onsets[-1] - onsets[-2]),
                             np.interp(t, onsets, k)))


def touchdowns_per_stride(touchdowns: Sequence[np.ndarray], stride_frequency: float,
                          window: tuple[float, float], leg_onsets: Sequence[np.ndarray] | None = None,
                          observed: tuple[float, float] | None = None) -> np.ndarray:
    """Per leg: touchdowns per stride (1 = the foot lands once a stride); NaN where the window
    holds too few strides.

    With each leg's own stance onsets (its oscillator's strides), time is read as that leg's
    continuous phase (cycles, as ``gait.relative_phases``, carried on past its first and last onset
    at those strides' rates). A foot whose landings sit at one phase m of its leg's cycle (locked:
    LOCKED_LANDINGS) is counted over the whole strides [m + j - 1/2, m + j + 1/2) that lie inside
    ``observed`` (the span its touchdowns were read from; the window if not given): counted in a
    window cut at some leg's onsets, a foot landing near them jitters in and out at the ends, 1 +-
    1/n for n strides, but not in strides cut half a stride from its landings, so a foot locked 1:1
    counts exactly 1 and a missed landing counts wherever it is. Any other foot, and every foot
    without onsets, is counted as touchdowns in the window [a, b) per stride of leg 0 in it (the
    window's ends are two of its onsets, ``stride_window``; (b - a) x stride_frequency without them)."""
    a, b = window
    t0, t1 = observed if observed is not None else window
    strides = (b - a) * stride_frequency
    if leg_onsets is not None:  # the window is the reference leg's (leg 0's) whole strides: count them
        ref0 = np.asarray(leg_onsets[0], dtype=float)
        n0 = np.count_nonzero((ref0 >= a) & (ref0 <= b)) - 1
        strides = float(n0) if n0 >= 1 and abs(strides - n0) < 0.5 else strides
    out = np.array([np.count_nonzero((np.asarray(o) >= a) & (np.asarray(o) < b)) / strides if strides >= 0.5
                    else math.nan for o in touchdowns], dtype=float)
    for j, o in enumerate(touchdowns if leg_onsets is not None else ()):
        ref = np.asarray(leg_onsets[j], dtype=float)
        ref = ref[(ref >= t0) & (ref <= t1)]
        if ref.size < 3:
            continue
        o = np.asarray(o, dtype=float)
        phi = _cycles(ref, o[(o >= t0) & (o <= t1)])
        if phi.size < 2:
            continue
        mean = np.mean(np.exp(2j * np.pi * phi))
        if abs(mean) < LOCKED_LANDINGS:
            continue
        m = (np.angle(mean) / (2.0 * np.pi)) % 1.0
        lo, hi = (float(x) for x in _cycles(ref, np.array([t0, t1])))
        first = m - 0.5 + math.ceil(lo - m + 0.5)    # the first stride edge inside the observed span
        last = m + 0.5 + math.floor(hi - m - 0.5)    # the last one
        if last - first >= 2.0 - 1e-9:
            out[j] = np.count_nonzero((phi >= first) & (phi < last)) / round(last - first)
    return out


def spring_response(t: np.ndarray, forcing: np.ndarray, k: float, c: float, sigma: float) -> np.ndarray:
    """Eq. (2)'s spring g'' = -c g' - k g + F in model time tau = sigma * t, driven by a forcing F
    sampled at body times t: the deflection the abstract spring would have under the same leg
    phases. The exact discretisation for F linear between samples (first-order hold), run as a
    recursive filter in C; it starts from the hold's rest, so its first few decay times 2 / (c sigma)
    are the start's transient (lsim from rest agrees to 1e-9 after them). Uneven samples are first
    resampled onto the finest step."""
    from scipy.signal import cont2discrete, lfilter

    t = np.asarray(t, dtype=float)
    f = np.asarray(forcing, dtype=float)
    if t.size < 2:
        return np.zeros_like(f)
    steps = np.diff(t)
    dt = float(steps.min())
    even = np.ptp(steps) <= 1e-9 * max(float(np.max(steps)), 1e-300)
    grid = t - t[0] if even else np.arange(0.0, t[-1] - t[0] + 0.5 * dt, dt)
    fg = f if even else np.interp(grid + t[0], t, f)
    # in body time: g_tt + c sigma g_t + k sigma^2 g = sigma^2 F
    num, den, _ = cont2discrete(([sigma * sigma], [1.0, c * sigma, k * sigma * sigma]), dt, method="foh")
    g = lfilter(np.ravel(num), np.ravel(den), fg)
    return g if even else np.interp(t - t[0], grid, g)


def springs_echo(t: np.ndarray, body: np.ndarray, springs: np.ndarray,
                 window: tuple[float, float]) -> tuple[float, float]:
    """How a body's trunk read-out echoes the abstract spring over ``window``: (RMS ratio,
    correlation) of the two signals with their window means removed. 1 and 1 = the body's trunk
    is Eq. (2)'s spring for these phases; a ratio below 1 forces the oscillator less than the
    spring would, a correlation below 1 is the lag and the shape the spring does not have. NaN
    where either signal is flat in the window (a standing body)."""
    t = np.asarray(t, dtype=float)
    inside = (t >= window[0]) & (t <= window[1])
    if np.count_nonzero(inside) < 3:
        return math.nan, math.nan
    b = np.asarray(body, dtype=float)[inside]
    s = np.asarray(springs, dtype=float)[inside]
    b, s = b - b.mean(), s - s.mean()
    sb, ss = float(np.sqrt(np.mean(b * b))), float(np.sqrt(np.mean(s * s)))
    if sb <= 1e-12 or ss <= 1e-12:
        return math.nan, math.nan
    return sb / ss, float(np.mean(b * s) / (sb * ss))
