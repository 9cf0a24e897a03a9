"""Continuation sweeps of one parameter, up and down, over any model that implements ``PointRunner``.

Each *lane* walks a sequence of parameter values; every point starts from the previous point's end
state plus a small seeded Gaussian perturbation (so a symmetric state can leave an unstable branch),
discards a transient and measures the rest (the runner decides how). Lanes advance together, one
point at a time, so a batched runner (the reduced models' compiled integrator) runs all lanes in one
call: the up and the down sweep, and every value of a second parameter in a 2-D map.

A down sweep starts either fresh at the top (its own random start, as the source's Fig. 3 sweeps
"down from 4.0") or, in a *hysteresis loop*, from the up sweep's end state (``Lane.follows``): the
protocol of a ramp up and back down, where the top's gait is the one the up sweep reached.

Randomness is drawn per (seed, lane id or its ``stream``, point): a lane gives the same numbers whether it runs alone,
in a group, in another process, or resumed from a ``PointStore`` after an interruption.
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
        """Run each (start state, parameter values) pair; return (end state, metrics) per point, the
        end state None where the point fell or diverged (its lane's next point starts fresh)."""
        ...


@dataclass(frozen=True)
class Lane:
    id: int
    """Global lane number: names its random stream and its stored points."""
    direction: str
    """'up' or 'down' (the order of ``values``)."""
    values: tuple[float, ...]
    fixed: dict[str, Any] = field(default_factory=dict)
    """Other parameters held on this lane (a 2-D map's second axis; a fit candidate's body)."""
    stream: int | None = None
    """The random stream's number, if not ``id``: a fit runs several candidates' lanes in one sweep
    (their own ids, for the store) and each draws the streams it draws alone."""

    follows: int | None = None
    """The id of a lane whose end state this lane starts from, once that lane has run its last point
    (a hysteresis loop's down sweep after its up sweep); None: a fresh start of its own."""

    @property
    def rng_id(self) -> int:
        return self.id if self.stream is None else self.stream


def grid(start: float, stop: float, step: float,
         names: tuple[str, str, str] = ("--from", "--to", "--step")) -> tuple[float, ...]:
    """Values from start to stop (inclusive, to 1e-9 of a step) by step; step's sign must point there.
    ``names``: the options that gave the three, for the messages (a map's --map-from ...)."""
    for name, v in zip(names, (start, stop, step)):
        if not math.isfinite(v):
            raise GaitshiftError(f"{name} must be a finite number, got {v}")
    if step == 0:
        raise GaitshiftError(f"{names[2]} must not be zero")
    if stop != start and (stop - start) * step < 0:
        raise GaitshiftError(f"{names[2]} {step} points away from {names[1]} {stop} (from {start}); flip its sign")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 100_000:
        raise GaitshiftError(f"the grid would have {n} points; use a larger {names[2]}")
    last = round(start + (n - 1) * step, 12)
    if abs(last - stop) > 1e-6 * abs(step):  # the grid is inclusive: a step that misses stop would drop it
        if n == 1:
            raise GaitshiftError(f"{names[2]} {step:g} is larger than {names[1]} {stop:g} - {names[0]} {start:g}: the "
                                 f"grid would hold {start:g} alone; give a {names[2]} that divides {abs(stop - start):g}")
        raise GaitshiftError(f"{names[2]} {step:g} from {names[0]} {start:g} does not land on {names[1]} {stop:g} "
                             f"(the last value would be {last:g}); give {names[1]} {last:g}, or a {names[2]} that "
                             f"divides {abs(stop - start):g}")
    return tuple(round(start + i * step, 12) for i in range(n))


def sweep_directions(values: Sequence[float]) -> tuple[str, str]:
    """The direction of a lane over ``values`` and of its return lane: ("up", "down"), or
    ("down", "up") for a grid given from the top."""
    return ("down", "up") if len(values) > 1 and values[-1] < values[0] else ("up", "down")


def lanes_for(values: Sequence[float], both_directions: bool,
              second: tuple[str, Sequence[float]] | None = None, *, loop: bool = False) -> list[Lane]:
    """A lane over ``values`` (and its return lane) for a 1-D sweep, or for each value of a second
    parameter; with ``loop`` each return lane continues from its first lane's end state (a
    hysteresis loop). A lane's direction names which way its value moves ("up": rising), so a grid
    given from the top sweeps "down" first and returns "up"."""
    check_loop(both_directions, loop)
    seconds: list[dict[str, float]] = [{}] if second is None else [{second[0]: s} for s in second[1]]
    first, back = sweep_directions(values)
    lanes: list[Lane] = []
    for fixed in seconds:
        lane = Lane(len(lanes), first, tuple(values), fixed)
        lanes.append(lane)
        if both_directions:
            lanes.append(Lane(len(lanes), back, tuple(reversed(values)), fixed, follows=lane.id if loop else None))
    return lanes


def check_loop(both_directions: bool, loop: bool) -> None:
    """A loop needs a return sweep to continue into."""
    if loop and not both_directions:
        raise GaitshiftError("--loop sweeps back from the first sweep's end: it needs --both-directions")


def loop_identity(loop: bool) -> dict[str, bool]:
    """The protocol's entry in a sweep store's identity: {"loop": True} for a loop, nothing for a
    fresh top, so a store written before --loop existed still resumes."""
    return {"loop": True} if loop else {}


def loop_units(lanes: Sequence[Lane]) -> list[list[Lane]]:
    """Lanes that must run together, in order: each lane that starts fresh with the lanes that follow
    it (a hysteresis loop's up and down sweep). A followed lane must be in ``lanes`` and start fresh
    itself (one level: no chains, so no cycles)."""
    ids = {l.id: l for l in lanes}
    units: dict[int, list[Lane]] = {l.id: [l] for l in lanes if l.follows is None}
    for lane in lanes:
        if lane.follows is None:
            continue
        if lane.follows not in ids:
            raise ValueError(f"lane {lane.id} follows lane {lane.follows}, which is not in this sweep")
        if lane.follows not in units:
            raise ValueError(f"lane {lane.id} follows lane {lane.follows}, which follows another itself "
                             "(a chain or a cycle); a lane can follow only one that starts fresh")
        units[lane.follows].append(lane)
    return list(units.values())


ENDED = ("fell", "diverged")
"""The row gaits of a point whose end is no start (its runner returned None): the next one restarts."""
RESTART_STREAM = 1
"""The fourth key of a restart's random stream, [seed, lane stream, point, RESTART_STREAM]: the
perturbations draw from [seed, lane stream, point]."""


def continuation(runner: PointRunner, param: str, lanes: Sequence[Lane], *, seed: int = 0,
                 perturbation: float = 1e-2, progress: bool = True, store: Any | None = None
                 ) -> list[dict[str, Any]]:
    """Run every lane's points in order; one tidy row per (lane, point), ordered by lane and point.

    With a ``store`` (a ``PointStore``), each finished point is saved at once and lanes resume after
    their last stored point.
    """
    if not lanes:
        return []
    n_points = len(lanes[0].values)
    if any(len(l.values) != n_points for l in lanes):
        raise ValueError("all lanes must have the same number of points")
    loop_units(lanes)  # every followed lane is here and starts fresh
    rows: dict[tuple[int, int], dict[str, Any]] = {}
    states: dict[int, Any] = {}
    next_index: dict[int, int] = {}
    done = store.done() if store is not None else {}
    for lane in lanes:
        n = min(done.get(lane.id, 0), n_points)
        next_index[lane.id] = n
        for j in range(n):
            # the lane's own label: a store written when a grid from the top was labelled "up"
            rows[(lane.id, j)] = dict(store.load(lane.id, j)["row"], direction=lane.direction)
        if n:
            states[lane.id] = store.load(lane.id, n - 1)["end_state"]
        elif lane.follows is None:
            states[lane.id] = runner.initial_state(np.random.default_rng([seed, lane.rng_id]))
    bar = tqdm(total=n_points * len(lanes), initial=len(rows), desc=f"{runner.name} {param}", unit="pt",
               disable=not progress, leave=False)
    try:
        while True:
            # a following lane waits until the lane it follows has run its last point
            pending = [l for l in lanes if next_index[l.id] < n_points
                       and (l.follows is None or next_index[l.follows] == n_points)]
            if not pending:
                break
            j = min(next_index[l.id] for l in pending)
            batch = [l for l in pending if next_index[l.id] == j]
            for l in batch:
                if j == 0 and l.follows is not None:
                    states[l.id] = states[l.follows]
            starts = [runner.perturb(states[l.id], np.random.default_rng([seed, l.rng_id, j]), perturbation)
                      for l in batch]
            values = [{**l.fixed, param: l.values[j]} for l in batch]
            for lane, v, (end, metrics) in zip(batch, values, runner.run_points(starts, values)):
                row = {"model": runner.name, "direction": lane.direction, "lane": lane.id, "index": j,
                       **v, **metrics}
                before = rows.get((lane.id, j - 1)) if j else (
                    rows.get((lane.follows, n_points - 1)) if lane.follows is not None else None)
                if before is not None and before["gait"] in ENDED:  # (an embodied row names its fresh start itself)
                    row.setdefault("restarted", True)
                if end is None:
                    # the point fell or diverged: its end is no start, so the lane's next point starts
                    # fresh, drawn from the lane's own stream (stored as the end, so a resume agrees)
                    end = runner.initial_state(np.random.default_rng([seed, lane.rng_id, j, RESTART_STREAM]))
                if store is not None:
                    store.save(lane.id, j, row, end)
                rows[(lane.id, j)] = row
                states[lane.id] = end
                next_index[lane.id] = j + 1
            bar.update(len(batch))
    finally:
        bar.close()
    return [rows[k] for k in sorted(rows)]
