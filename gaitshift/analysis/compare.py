"""Embodied against reduced: the numbers of the comparison, computed from the two sweep tables.

Both tables share the reduced model's axis ``omega`` (omega_m; the body runs at omega_rad_s =
sigma * omega_m, see README "Time-scale mapping"). Everything here is a pure function of the rows,
so a report can be recomputed from its CSV files and checked.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .transitions import agreement, differing, hysteresis, in_sweep_order

Row = dict[str, Any]


def _f(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def peak_normalised(rows: Sequence[Row], key: str) -> list[float]:
    """Values of ``key`` divided by the largest finite value over all rows (NaN where missing)."""
    vals = np.array([_f(r.get(key)) for r in rows])
    top = np.nanmax(np.abs(vals)) if np.any(np.isfinite(vals)) else math.nan
    return list(vals / top) if top and math.isfinite(top) else [math.nan] * len(rows)


def transition_table(rows: Sequence[Row], param: str = "omega") -> list[dict[str, Any]]:
    """Each transition between named gaits ('other', falls and divergences stepped over): where up and
    where down (the first value of the new gait), and the loop's width between the changes' middles
    (transitions.Hysteresis.width)."""
    return [{"lower": h.lower, "upper": h.upper, "up": h.up, "down": h.down, "width": h.width}
            for h in hysteresis(rows, param)]


def transitions_by_pair(table: Sequence[dict[str, Any]]) -> dict[tuple[str, str], dict[str, Any]]:
    """A transition table keyed by (lower, upper). A gait that flickers inside a band makes a pair
    appear again, unpaired: the entry with both directions found is kept, else the first."""
    def paired(t: dict[str, Any]) -> bool:
        return math.isfinite(_f(t["up"])) and math.isfinite(_f(t["down"]))
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for t in table:
        k = (t["lower"], t["upper"])
        if k not in out or (paired(t) and not paired(out[k])):
            out[k] = t
    return out


def cot_minima(rows: Sequence[Row], speed_key: str = "forward_speed_m_s",
               cot_key: str = "cost_of_transport") -> list[dict[str, Any]]:
    """Hoyt & Taylor's test per gait: is the cost of transport lowest at a speed *inside* the gait's range?

    A gait with fewer than 3 points with a cost cannot be tested (interior = None).
    """
    out = []
    gaits = sorted({r["gait"] for r in rows} - {"fell", "diverged"})  # outcomes, not gaits
    for g in gaits:
        pts = sorted(((_f(r.get(speed_key)), _f(r.get(cot_key))) for r in rows if r["gait"] == g),
                     key=lambda p: p[0])
        pts = [p for p in pts if math.isfinite(p[0]) and math.isfinite(p[1]) and p[1] > 0]
        if len(pts) < 3:
            out.append({"gait": g, "points": len(pts), "min_speed": None, "min_cot": None, "interior": None})
            continue
        i = int(np.argmin([p[1] for p in pts]))
        out.append({"gait": g, "points": len(pts), "min_speed": pts[i][0], "min_cot": pts[i][1],
                    "interior": 0 < i < len(pts) - 1})
    return out


def by_contacts(body: Sequence[Row]) -> list[Row]:
    """The body's rows with ``gait`` read from the real foot contacts instead of the CPG phases (a
    fall or divergence stays what it is)."""
    return [dict(r, gait=r["gait"] if r["gait"] in ("fell", "diverged") else (r.get("gait_contacts") or "other"))
            for r in body]


def contacts_match_cpg(body: Sequence[Row]) -> dict[str, Any]:
    """In how many stepping cells (CPG gait neither stand nor a fall) the gait from the contacts is the
    gait from the CPG phases."""
    stepping = [r for r in body if r.get("gait_cpg") not in (None, "", "stand") and r["gait"] not in ("fell", "diverged")]
    same = sum(1 for r in stepping if r.get("gait_contacts") == r.get("gait_cpg"))
    return {"cells": len(stepping), "same": same, "fraction": same / len(stepping) if stepping else math.nan}


def _flagged(rows: Sequence[Row], key: str) -> int:
    """Rows whose boolean ``key`` is set (a bool, or its text in a table read back)."""
    return sum(1 for r in rows if str(r.get(key)) in ("True", "true", "1"))


def falls(rows: Sequence[Row]) -> int:
    """Rows whose body fell."""
    return _flagged(rows, "fell")


def divergences(rows: Sequence[Row]) -> int:
    """Rows whose simulation diverged (MuJoCo's bad accelerations: no numbers, no gait)."""
    return _flagged(rows, "diverged")


SPRING_CHANNELS = ("g_x", "g_y", "psi")


def springs_echo_by_gait(body: Sequence[Row]) -> list[dict[str, Any]]:
    """Per contact gait (stepping cells, sweep order of first appearance): how the body's trunk
    read-out echoes Eq. (2)'s springs driven by the body's own phases, the median over the
    gait's cells of each channel's RMS ratio and correlation (``metrics.springs_echo``; the
    columns ``springs_rms_ratio_<channel>``, ``springs_correlation_<channel>``)."""
    out: dict[str, dict[str, Any]] = {}
    for r in body:
        gait = r.get("gait_contacts")
        if not gait or gait == "stand" or str(r.get("fell")) == "True":
            continue
        cell = out.setdefault(gait, {"gait": gait, "cells": 0, "rows": []})
        cell["cells"] += 1
        cell["rows"].append(r)
    for cell in out.values():
        rows = cell.pop("rows")
        for what in ("rms_ratio", "correlation"):
            cell[what] = {}
            for ch in SPRING_CHANNELS:
                vals = [_f(r.get(f"springs_{what}_{ch}")) for r in rows]
                vals = [v for v in vals if math.isfinite(v)]
                if vals:
                    cell[what][ch] = float(np.median(vals))
    return list(out.values())


def agreement_by_direction(reduced: Sequence[Row], body: Sequence[Row], param: str = "omega") -> dict[str, float]:
    """Agreement of the two tables in each sweep direction, {"up": ..., "down": ...}; NaN in a
    direction that one of them does not sweep (a one-way compare)."""
    out = {}
    for d in ("up", "down"):
        a, b = [r for r in reduced if r["direction"] == d], [r for r in body if r["direction"] == d]
        out[d] = agreement(a, b, param, param) if a and b else math.nan
    return out


def summarize(reduced: Sequence[Row], body: Sequence[Row], param: str = "omega") -> dict[str, Any]:
    """Everything the comparison report states, from the two tables. Agreement is given twice: with
    the body's gait from its CPG phases (the controller's intent) and from its foot contacts (what a
    video or a gait diagram shows)."""
    gaits_by = lambda rows, d: [(_f(r[param]), r["gait"]) for r in in_sweep_order(rows, param, d)]  # noqa: E731
    contacts = by_contacts(body)
    return {
        "agreement": agreement(reduced, body, param, param),
        "agreement_up": agreement_by_direction(reduced, body, param)["up"],
        "agreement_contacts": agreement(reduced, contacts, param, param),
        "agreement_contacts_up": agreement_by_direction(reduced, contacts, param)["up"],
        "contacts_match_cpg": contacts_match_cpg(body),
        "transitions": {"reduced": transition_table(reduced, param), "embodied": transition_table(body, param),
                        "embodied_contacts": transition_table(contacts, param)},
        "hysteresis_points": {"reduced": differing(reduced, param), "embodied": differing(body, param)},
        "gaits": {"reduced": {d: gaits_by(reduced, d) for d in ("up", "down")},
                  "embodied": {d: gaits_by(body, d) for d in ("up", "down")},
                  "embodied_contacts": {d: gaits_by(contacts, d) for d in ("up", "down")}},
        "peak_v": {"reduced": _peak(reduced, param, "v"),
                   "embodied": _peak(body, param, "forward_speed_body_lengths_s")},
        "cot_minima": cot_minima(body),
        "falls": falls(body),
        "diverged": divergences(body),
        "springs_echo": springs_echo_by_gait(body),
    }


def seed_summary(reduced: Sequence[Row], body: Sequence[Row], param: str = "omega") -> dict[str, Any]:
    """One seed's headline numbers and, for a quadruped, issue 13's measures (``fidelity.measures``)."""
    from .fidelity import measures
    out: dict[str, Any] = {
        "agreement_contacts": agreement_by_direction(reduced, by_contacts(body), param),
        "agreement_cpg": agreement_by_direction(reduced, body, param),
        "contacts_match_cpg": contacts_match_cpg(body),
        "falls": falls(body),
        "diverged": divergences(body),
    }
    if body and str(body[0].get("model", "")).endswith("quadruped"):
        out["measures"] = measures(reduced, body, param)
    return out


def _peak(rows: Sequence[Row], param: str, key: str) -> dict[str, Any] | None:
    """The row with the largest finite ``key``; None where no row has one (every point fell or diverged)."""
    finite = [r for r in rows if math.isfinite(_f(r.get(key)))]
    if not finite:
        return None
    best = max(finite, key=lambda r: _f(r.get(key)))
    return {param: _f(best[param]), key: _f(best.get(key)), "gait": best["gait"], "direction": best["direction"]}
