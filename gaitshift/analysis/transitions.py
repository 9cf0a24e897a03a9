"""Gait transitions, hysteresis and agreement, read from sweep tables (rows of dicts).

Shared by ``reproduce`` (the reduced models) and ``compare`` (reduced against embodied).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

Row = dict[str, Any]


def in_sweep_order(rows: Iterable[Row], param: str, direction: str) -> list[Row]:
    """One direction's rows, in the order the sweep visited them."""
    return sorted((r for r in rows if r["direction"] == direction), key=lambda r: float(r[param]),
                  reverse=(direction == "down"))


@dataclass(frozen=True)
class Transition:
    value: float
    """The first swept value at which the new gait is seen."""
    before: str
    after: str
    last: float = math.nan
    """The last swept value of the old gait before it (the change lies between ``last`` and ``value``;
    gaits stepped over sit between them)."""

    @property
    def midpoint(self) -> float:
        """Where the change lies, as the middle of the values between which it happened."""
        return 0.5 * (self.last + self.value)


OUTCOMES = ("fell", "diverged")
"""Row "gaits" that are outcomes, not gaits: a sweep steps over them as over 'other' (a lane that
fell restarts fresh; the fall is counted where falls are)."""


def transitions(rows: Iterable[Row], param: str, direction: str, skip: Sequence[str] = ()) -> list[Transition]:
    """Changes of gait along one direction; gaits in ``skip`` (e.g. 'other') are stepped over."""
    out: list[Transition] = []
    prev: str | None = None
    prev_value = math.nan
    for r in in_sweep_order(rows, param, direction):
        g = r["gait"]
        if g in skip:
            continue
        if prev is not None and g != prev:
            out.append(Transition(float(r[param]), prev, g, prev_value))
        prev, prev_value = g, float(r[param])
    return out


@dataclass(frozen=True)
class Hysteresis:
    lower: str
    """The gait on the low side of the transition."""
    upper: str
    up: float
    """Where lower -> upper happens sweeping up: the first value of ``upper`` (NaN if it does not)."""
    down: float
    """Where upper -> lower happens sweeping down: the first value of ``lower`` (NaN if it does not)."""
    up_mid: float = math.nan
    down_mid: float = math.nan
    """The middles of the steps across which each change happened (Transition.midpoint)."""

    @property
    def width(self) -> float:
        """The loop's width between the changes' middles, so up and down sweeps that change at the
        same step give 0. (``up - down``, the first values of the new gaits, is one step wider: a
        grid with no hysteresis at all would show a loop of one step.)"""
        return round(self.up_mid - self.down_mid, 9)  # grid values' float noise off (0.6, not 0.5999999999999999)


def hysteresis(rows: Sequence[Row], param: str, skip: Sequence[str] = ("other",) + OUTCOMES) -> list[Hysteresis]:
    """Pair each up transition A->B with the down transition B->A (the first occurrence of each
    going up, and the first met going down)."""
    up = transitions(rows, param, "up", skip)
    down = {(t.after, t.before): t for t in reversed(transitions(rows, param, "down", skip))}
    out = []
    for t in up:
        d = down.pop((t.before, t.after), None)
        out.append(Hysteresis(t.before, t.after, t.value, d.value if d else math.nan,
                              t.midpoint, d.midpoint if d else math.nan))
    out += [Hysteresis(lo, hi, math.nan, d.value, math.nan, d.midpoint) for (lo, hi), d in down.items()]
    return out


def differing(rows: Sequence[Row], param: str) -> list[float]:
    """Values at which the up and the down sweep end in different gaits."""
    up = {float(r[param]): r["gait"] for r in rows if r["direction"] == "up"}
    down = {float(r[param]): r["gait"] for r in rows if r["direction"] == "down"}
    return sorted(x for x in up if x in down and up[x] != down[x])


def agreement(a: Sequence[Row], b: Sequence[Row], key_a: str, key_b: str, ndigits: int = 6) -> float:
    """Fraction of grid points (direction, value) present in both tables where the gaits agree.

    ``key_a``/``key_b`` name the column that holds each table's value on the common axis (for the
    body, the reduced-model omega its omega maps to).
    """
    ga = {(r["direction"], round(float(r[key_a]), ndigits)): r["gait"] for r in a}
    gb = {(r["direction"], round(float(r[key_b]), ndigits)): r["gait"] for r in b}
    common = ga.keys() & gb.keys()
    if not common:
        raise ValueError("the two sweeps share no grid point")
    return sum(ga[k] == gb[k] for k in common) / len(common)


def majority_gaits(tables: Sequence[Sequence[Row]], param: str, ndigits: int = 6) -> list[Row]:
    """One table from several sweeps of the same grid: at each (direction, value), the row of the
    first table whose gait most tables show (a tie goes to the earliest table's gait among the
    tied), so a transitional cell reads as what the model does in most draws, not in one."""
    if not tables:
        raise ValueError("majority_gaits needs at least one table")
    key = lambda r: (r["direction"], round(float(r[param]), ndigits))  # noqa: E731
    by = [{key(r): r for r in t} for t in tables]
    if any(b.keys() != by[0].keys() for b in by[1:]):
        raise ValueError("majority_gaits: the tables do not sweep the same (direction, value) cells")
    out = []
    for r in tables[0]:
        rows = [b[key(r)] for b in by]
        gaits = [x["gait"] for x in rows]
        # max() keeps the first of equal counts: the earliest table's gait among the tied
        best = max(dict.fromkeys(gaits), key=gaits.count)
        out.append(next(x for x in rows if x["gait"] == best))
    return out


ABBREVIATIONS = {"stand": "St", "walk": "Wk", "trot": "Tr", "pace": "Pc", "bound": "Bd", "pronk": "Pk",
                 "hop": "Hp", "other": "--", "fell": "F", "diverged": "D"}
"""Two-letter gait names for compact tables ('--': stepping, but no template fits)."""


def gait_table(rows: Sequence[Row], param: str, key: str = "gait") -> list[str]:
    """Text lines: the swept values, then each direction's gaits under them."""
    values = sorted({float(r[param]) for r in rows})
    lines = [f"{param:>6} " + " ".join(f"{v:>4g}" for v in values)]
    for d in ("up", "down"):
        by = {float(r[param]): r.get(key) for r in rows if r["direction"] == d}
        if by:
            lines.append(f"{d:>6} " + " ".join(f"{ABBREVIATIONS.get(by.get(v), '??') if v in by else '':>4}"
                                               for v in values))
    return lines
