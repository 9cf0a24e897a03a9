"""Continuation sweeps of one parameter, up and down, over any model that implements ``PointRunner``.

Each *lane* walks a sequence of parameter values; every point starts from the previous point's end
state plus a small seeded Gaussian perturbation (so a symmetric state can leave an unstable branch),
discards a transient and measures the rest (the runner decides how). Lanes advance together, one
point at a time, so a batched runner (the reduced models' compiled integrator) runs all lanes in one
call: the up and the down sweep, and every value of a second parameter in a 2-D map.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, Sequence

import numpy as np
from tqdm import tqdm

from ..errors import GaitshiftError


class PointRunner(Protocol):
    """What a model offers the sweep: start states, perturbation, and a batch of points."""

    name: str

    def initial_state(self, rng: np.random.Generator) -> Any: ...

    def perturb(self, state: Any, rng: np.random.Generator, scale: float) -> Any: ...

    def run_points(self, states: Sequence[Any], values: Sequence[dict[str, float]]
                   ) -> list[tuple[Any, dict[str, Any]]]:
        """Run each (start state, parameter values) pair; return (end state, metrics) per point."""
        ...


@dataclass(frozen=True)
class Lane:
    direction: str
    """'up' or 'down' (the order of ``values``)."""
    values: tuple[float, ...]
    fixed: dict[str, float] = field(default_factory=dict)
    """Other parameters held on this lane (a 2-D map's second axis)."""


def grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    """Values from start to stop (inclusive, to 1e-9 of a step) by step; step's sign must point there."""
    for name, v in (("--from", start), ("--to", stop), ("--step", step)):
        if not math.isfinite(v):
            raise GaitshiftError(f"{name} must be a finite number, got {v}")
    if step == 0:
        raise GaitshiftError("--step must not be zero")
    if stop != start and (stop - start) * step < 0:
        raise GaitshiftError(f"--step {step} points away from --to {stop} (from {start}); flip its sign")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 100_000:
        raise GaitshiftError(f"the grid would have {n} points; use a larger --step")
    return tuple(round(start + i * step, 12) for i in range(n))


def lanes_for(values: Sequence[float], both_directions: bool,
              second: tuple[str, Sequence[float]] | None = None) -> list[Lane]:
    """Up lanes (and down lanes) for a 1-D sweep, or for each value of a second parameter."""
    seconds: list[dict[str, float]] = [{}] if second is None else [{second[0]: s} for s in second[1]]
    lanes = []
    for fixed in seconds:
        lanes.append(Lane("up", tuple(values), fixed))
        if both_directions:
            lanes.append(Lane("down", tuple(reversed(values)), fixed))
    return lanes


def continuation(runner: PointRunner, param: str, lanes: Sequence[Lane], *, seed: int = 0,
                 perturbation: float = 1e-2, progress: bool = True) -> list[dict[str, Any]]:
    """Run every lane's points in order; one tidy row per (lane, point)."""
    if not lanes:
        return []
    n_points = len(lanes[0].values)
    if any(len(l.values) != n_points for l in lanes):
        raise ValueError("all lanes must have the same number of points")
    rngs = [np.random.default_rng([seed, i]) for i in range(len(lanes))]
    states = [runner.initial_state(r) for r in rngs]
    rows: list[dict[str, Any]] = []
    bar = tqdm(total=n_points * len(lanes), desc=f"{runner.name} {param}", unit="pt",
               disable=not progress, leave=False)
    try:
        for j in range(n_points):
            starts = [runner.perturb(s, r, perturbation) for s, r in zip(states, rngs)]
            values = [{**l.fixed, param: l.values[j]} for l in lanes]
            results = runner.run_points(starts, values)
            for i, (lane, (end, metrics)) in enumerate(zip(lanes, results)):
                states[i] = end
                rows.append({"model": runner.name, "direction": lane.direction, "lane": i, "index": j,
                             **values[i], **metrics})
            bar.update(len(lanes))
    finally:
        bar.close()
    return rows
