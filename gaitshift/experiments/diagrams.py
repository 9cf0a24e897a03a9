"""Hildebrand gait diagrams: the body's footfalls (from its foot contacts) beside the reduced model's
(from its phases, stance = sin theta < 0) at the same omega_m, over the last two strides.

The body's stance is the debounced contact signal the metrics use (analysis.gait.footfall_contacts),
so the picture shows exactly what the contact gait was judged from.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

from ..analysis import gait as gait_mod
from ..analysis import metrics as metrics_mod
from ..output import figures


def body_panel(result: Any, legs: Sequence[str]) -> dict[str, Any]:
    """A diagram panel from an embodied episode (recorded trajectory and metrics)."""
    m, traj = result.metrics, result.trajectory
    t = traj["time"]
    start = int(round(result.config.transient * t.size))
    f = m.get("stride_frequency_hz") or 0.0
    period = 1.0 / f if f > 0 else 0.0
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    stance = gait_mod.footfall_contacts(traj["contact"][start:], dt, period)
    return {"title": "body, foot contacts", "t": t[start:], "stance": stance, "legs": legs, "period": period,
            "gait": m.get("gait_contacts"), "duty": m.get("duty_factor_contacts"),
            "flight": m.get("flight_fraction_contacts")}


def reduced_panel(model: Any, metrics: dict[str, Any], batch: Any) -> dict[str, Any]:
    """A diagram panel from a reduced run (its samples and metrics)."""
    theta = batch.states[0, :, : len(model.leg_names)]
    f = metrics.get("stride_frequency") or 0.0
    return {"title": "reduced model, CPG phases", "t": batch.t, "stance": metrics_mod.in_stance(theta),
            "legs": model.leg_names, "period": 1.0 / f if f > 0 else 0.0, "gait": metrics.get("gait"),
            "duty": [metrics.get(f"duty_{n}") for n in model.leg_names], "flight": metrics.get("flight")}


def gait_diagrams(out: str | os.PathLike, body: str, omegas: Sequence[float], *, seed: int = 0,
                  duration: float = 20.0, overrides: dict[str, Any] | None = None) -> list[Path]:
    """One figure per omega_m: the reduced model's diagram beside the body's. Returns the files."""
    from ..reduced.models import get_model
    from ..reduced.simulate import run_single
    from . import episode
    model = get_model(body)
    out = Path(out)
    files = []
    for w in omegas:
        metrics, batch = run_single(model, model.make_params(omega=float(w)), seed=seed)
        cfg = episode.make_config(model=body, omega=float(w), duration=duration, seed=seed, **(overrides or {}))
        result = episode.run_episode(cfg)
        path = out / f"diagram_omega{w:g}.png"
        figures.gait_diagram_figure(path, [reduced_panel(model, metrics, batch),
                                           body_panel(result, model.leg_names)],
                                    f"{body}, ω_m = {w:g}: gait diagrams (bars = stance)")
        files.append(path)
    return files
