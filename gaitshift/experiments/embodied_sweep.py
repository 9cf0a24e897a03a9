"""Embodied gait-transition sweeps: omega up and down with continuation (run_segment chained).

Each point starts from the previous point's end state (MuJoCo state, phases, hip targets); the
first point of a sweep starts from the home pose with seeded random phases. A point that falls
or diverges is recorded, and the next point restarts from home (same seed) so a sweep continues.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Sequence

from gaitshift.experiments.episode import EpisodeConfig, EpisodeState, run_segment

QUADRUPED_OMEGAS: tuple[float, ...] = (0.2, 0.35, 0.5, 0.65, 0.8, 1.0, 1.25, 1.5, 1.75, 2.0, 2.2,
                                       2.4, 2.7, 3.0, 3.4, 3.8, 4.1, 4.4, 4.7, 5.0)
"""The notes' grid (reduced units)."""


@dataclass(frozen=True)
class SweepPoint:
    omega: float
    direction: str
    metrics: dict[str, Any]
    restarted: bool
    """True when this point started from home because the previous one fell or diverged."""


def sweep(base: EpisodeConfig, omegas: Sequence[float], hold_s: float | Sequence[float],
          direction: str = "up") -> list[SweepPoint]:
    """Sweep ``omegas`` (given in increasing order) up or down with continuation.

    ``hold_s``: seconds per point (a number, or one per omega in the given order).
    """
    if direction not in ("up", "down"):
        raise ValueError("direction must be 'up' or 'down'")
    holds = [float(hold_s)] * len(omegas) if isinstance(hold_s, (int, float)) else list(hold_s)
    pairs = list(zip(omegas, holds))
    if direction == "down":
        pairs = pairs[::-1]
    state: EpisodeState | None = None
    out: list[SweepPoint] = []
    restarted = False
    for om, hold in pairs:
        cfg = dataclasses.replace(base, omega=float(om), duration=hold, record=False)
        end, met = run_segment(state, cfg)
        out.append(SweepPoint(float(om), direction, met, restarted))
        bad = met["fell"] or met["diverged"]
        state, restarted = (None, True) if bad else (end, False)
    return out


GAIT_ABBREV = {"stand": "St", "walk": "Wk", "trot": "Tr", "pace": "Pc", "bound": "Bd",
               "pronk": "Pk", "other": "--", "hop": "Hp", None: "??"}


def table(points: list[SweepPoint], key: str = "gait_cpg") -> str:
    """One-line gait row in the notes' abbreviations (F = fell, D = diverged), in omega order."""
    pts = sorted(points, key=lambda p: p.omega)
    cells = []
    for p in pts:
        m = p.metrics
        cells.append("F" if m["fell"] else "D" if m["diverged"] else GAIT_ABBREV.get(m.get(key), "??"))
    return " ".join(f"{c:>3}" for c in cells)
