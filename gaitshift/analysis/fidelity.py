"""Issue 13's measures of an embodied quadruped against its reduced model, from the two sweep tables.

A body is judged by its footfalls: every measure here reads the gait from the real foot contacts
(``gait_contacts``), with the CPG phases beside it where the issue asks for both. Each measure is a
row {measure, wanted, measured, met}; ``met`` is None where the issue asks only for a report (the
Froude numbers). Pure functions of the rows, as ``analysis.compare``.
"""
from __future__ import annotations

import math
import statistics
from typing import Any, Sequence

from .compare import (Row, _f, agreement_by_direction, by_contacts, contacts_match_cpg, divergences, falls,
                      transition_table, transitions_by_pair)
from .transitions import in_sweep_order

ANIMAL_DUTY = {"walk": (0.5, 1.0), "trot": (0.35, 0.6), "bound": (0.0, 0.5), "pronk": (0.0, 0.5)}
"""Contact duty factors of animals' gaits (issue 13: a walk keeps each foot down more than half
the stride, a trot 0.35-0.6, a bound or a pronk less than half): a cell whose named contact gait
has a foot outside its range is a gait in name only (a bound that shuffles with duty 0.7). The
ends count as inside: a duty factor measured at exactly 0.5 is the edge of both a walk and a bound."""
TOUCHDOWNS_MIN = 1.0
"""Touchdowns per stride that count as "lands every stride" (issue 13: >= 1 touchdown per stride
for every leg): metrics.touchdowns_per_stride counts a foot over whole strides cut half a stride from
its own landings, so a foot locked 1:1 gives exactly 1 and one that misses a stride of n - 1 gives
1 - 1/(n - 1)."""
CLEARANCE_MIN = 0.01
"""m: the sole's height at the top of a swing that counts as lifting clear (issue 13)."""
INVERTED_BELOW = 0.5
"""A cell's mean contact in stance below which its feet invert their phases: a foot unrelated to
its phase is down in its stance half of the time."""
BAND_MIN = 3
"""Grid points a gait's band must span in each direction (issue 13, on the 0.2 grid)."""
HYSTERESIS_MIN = 0.4
"""omega_m: the smallest trot-bound and bound-pronk loop width issue 13 accepts, between the middles of
the steps where the gait changes (the reduced model on the 0.2 grid: 0.5 and 0.8-0.9; the issue's 0.8
and 1.0 are between the first cells of the new gaits, one step wider and more where 'other' cells lie
between)."""
TRANSITION_TOLERANCE = 0.1
"""Largest relative distance of a body's transition from the reduced one's."""
AGREEMENT_MIN = 0.8
TROT_SPEED_BL = 1.0
"""Body lengths / s a trot should reach (a dog trots at 2-4)."""
GAITS = ("stand", "walk", "trot", "bound", "pronk")
ALEXANDER_FROUDE = {"walk→trot": "≈ 0.5", "trot→bound": "2-3"}


def _legs(r: Row, prefix: str) -> list[float]:
    return [_f(v) for k, v in r.items() if k.startswith(prefix)]


def _width(w: float) -> str:
    """A loop's width as measured (0.375 on a 0.25 grid, not a rounded 0.4 beside a 0.4 bar it misses)."""
    return f"{round(w, 3):g}" if math.isfinite(w) else "—"


def _alive(r: Row) -> bool:
    return r["gait"] not in ("fell", "diverged")


def stepping_cells(body: Sequence[Row]) -> list[Row]:
    """Cells where the body steps, by its CPG phases or by its feet (the body still up): a CPG that
    steps while the feet stay down (contact gait "stand") is a foot that does not lift."""
    still = (None, "", "stand")
    return [r for r in body if _alive(r) and (r.get("gait_cpg") not in still or r.get("gait_contacts") not in still)]


def _lands(r: Row) -> bool:
    """Every foot of the cell lands at least TOUCHDOWNS_MIN times a stride."""
    td = _legs(r, "touchdowns_per_stride_")
    return bool(td) and all(math.isfinite(v) and v >= TOUCHDOWNS_MIN - 1e-9 for v in td)


def _clears(r: Row) -> bool:
    """Every foot of the cell peaks at least CLEARANCE_MIN above the floor in its swings."""
    clear = _legs(r, "swing_clearance_m_")
    return bool(clear) and all(math.isfinite(v) and v >= CLEARANCE_MIN for v in clear)


CONTACT_DUTY = ("gait_contacts", "duty_factor_contacts_")
"""(gait key, duty columns' prefix) of a body's rows: its feet."""
PHASE_DUTY = ("gait", "duty_")
"""The same of a reduced model's rows: its phases' stance (sin theta < 0), the only feet it has."""
BODY_LEGS = ("LF", "RF", "LH", "RH", "L", "R")
"""The duty columns read: prefix + leg, exactly, for a quadruped's legs or a biped's (a bare prefix
such as PHASE_DUTY's would also match a body row's other duty columns)."""


def _duty_cells(rows: Sequence[Row], source: tuple[str, str]) -> list[tuple[str, list[float]]]:
    gait_key, prefix = source
    return [(r[gait_key], [d for d in (_f(r[prefix + leg]) for leg in BODY_LEGS if prefix + leg in r) if math.isfinite(d)])
            for r in rows if r.get(gait_key) in ANIMAL_DUTY and _alive(r)]


def duty_outside(rows: Sequence[Row], source: tuple[str, str] = CONTACT_DUTY) -> float:
    """Fraction of the cells with a named gait of ANIMAL_DUTY in which some leg's duty factor lies
    outside that gait's range (0 where no cell has such a gait): a body's by its contacts
    (``CONTACT_DUTY``), a reduced model's by its phases (``PHASE_DUTY``)."""
    cells = _duty_cells(rows, source)
    bad = sum(any(not (ANIMAL_DUTY[g][0] <= d <= ANIMAL_DUTY[g][1]) for d in legs) for g, legs in cells)
    return bad / len(cells) if cells else 0.0


def _reduced_duty(reduced: Sequence[Row], spans: str) -> str:
    """The reduced model's own share of named cells inside the ranges, by its phases, and its spans."""
    return f"{fmt_value(100 * (1 - duty_outside(reduced, PHASE_DUTY)), 0)} % inside, {spans}" if spans else "—"


def duty_ranges(rows: Sequence[Row], source: tuple[str, str]) -> dict[str, tuple[float, float]]:
    """Per named gait of ANIMAL_DUTY: the lowest and highest leg duty factor over its cells, by a
    body's contacts (``CONTACT_DUTY``) or a reduced model's phases (``PHASE_DUTY``)."""
    out: dict[str, tuple[float, float]] = {}
    for g, legs in _duty_cells(rows, source):
        if legs:
            lo, hi = out.get(g, (math.inf, -math.inf))
            out[g] = (min(lo, *legs), max(hi, *legs))
    return {g: out[g] for g in ANIMAL_DUTY if g in out}


def feet_short(body: Sequence[Row]) -> float:
    """Fraction of the stepping cells in which some foot does not step clear: it lands less than
    TOUCHDOWNS_MIN times a stride, or its swings peak below CLEARANCE_MIN (0 where none steps)."""
    step = stepping_cells(body)
    return sum(not (_lands(r) and _clears(r)) for r in step) / len(step) if step else 0.0


def _named_contact_in_stance(body: Sequence[Row]) -> list[tuple[str, float]]:
    """(contact gait, legs' mean contact in stance) of the stepping cells with a named gait (walk ...
    pronk) that carry the column (metrics.contact_in_stance; rows stored before it have none)."""
    out = []
    for r in stepping_cells(body):
        legs = [v for v in _legs(r, "contact_in_stance_") if math.isfinite(v)]
        if r.get("gait_contacts") in GAITS[1:] and legs:
            out.append((r["gait_contacts"], sum(legs) / len(legs)))
    return out


def feet_inverted(body: Sequence[Row]) -> float:
    """Fraction of the stepping cells with a named contact gait whose legs' mean contact in stance is
    below INVERTED_BELOW: feet that are down while their phases swing (0 where no such cell)."""
    cells = _named_contact_in_stance(body)
    return sum(m < INVERTED_BELOW for _, m in cells) / len(cells) if cells else 0.0


def contact_in_stance_by_gait(body: Sequence[Row]) -> dict[str, tuple[float, float, float]]:
    """Per named contact gait: the median, lowest and highest over its cells of the legs' mean
    contact in stance."""
    cells = _named_contact_in_stance(body)
    out: dict[str, tuple[float, float, float]] = {}
    for g in GAITS[1:]:
        vals = [m for gg, m in cells if gg == g]
        if vals:
            out[g] = (float(statistics.median(vals)), min(vals), max(vals))
    return out


def trot_speeds(body: Sequence[Row]) -> list[float]:
    """Forward speeds (body lengths / s) of the cells whose contact gait is a trot."""
    v = [_f(r.get("forward_speed_body_lengths_s")) for r in body if r.get("gait_contacts") == "trot" and _alive(r)]
    return [x for x in v if math.isfinite(x)]


def fastest_trot(body: Sequence[Row], param: str = "omega") -> tuple[float, float, str] | None:
    """(body lengths / s, the parameter's value, direction) of the fastest cell whose contact gait
    is a trot; None where none is."""
    cells = [(_f(r.get("forward_speed_body_lengths_s")), _f(r.get(param)), str(r.get("direction", "")))
             for r in body if r.get("gait_contacts") == "trot" and _alive(r)]
    cells = [c for c in cells if math.isfinite(c[0])]
    return max(cells, key=lambda c: c[0]) if cells else None


def longest_band(rows: Sequence[Row], param: str, direction: str, gait: str) -> int:
    """Most consecutive grid points of ``gait`` (row key ``gait``) in one sweep direction."""
    best = run = 0
    for r in in_sweep_order(rows, param, direction):
        run = run + 1 if r["gait"] == gait else 0
        best = max(best, run)
    return best


def _froude_at(contacts: Sequence[Row], param: str, lower: str, upper: str, which: str) -> tuple[float, float]:
    """(omega, Froude) of the body going up at a lower -> upper transition: the first ``upper`` cell
    (which = "upper") or the last ``lower`` cell before it (which = "lower"); only 'other' cells and
    falls may lie between them."""
    rows = in_sweep_order(contacts, param, "up")
    last_lower = None
    for r in rows:
        if r["gait"] == lower:
            last_lower = r
        elif r["gait"] == upper and last_lower is not None:
            pick = r if which == "upper" else last_lower
            return _f(pick[param]), _f(pick.get("froude"))
        elif r["gait"] not in ("other", "fell", "diverged"):
            last_lower = None  # another named gait between: lower -> upper is not this change
    return math.nan, math.nan


def fmt_value(x: float, digits: int = 2) -> str:
    """A measure's number as the report prints it; "—" where there is none (NaN: a direction or a
    gait the tables lack)."""
    return "—" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def measures(reduced: Sequence[Row], body: Sequence[Row], param: str = "omega") -> list[dict[str, Any]]:
    """Issue 13's points 1-5 for one seed's reduced and body sweeps (both directions; a one-way
    compare's rows that need both are reported, not judged)."""
    contacts = by_contacts(body)
    out: list[dict[str, Any]] = []

    def add(measure: str, wanted: str, measured: str, met: bool | None) -> None:
        out.append({"measure": measure, "wanted": wanted, "measured": measured, "met": met})

    # 1. footfalls are gaits
    m = contacts_match_cpg(body)
    pct = 100 * m["fraction"]
    # a share just under the 90 % would round to it: one decimal there, so the figure shows the miss
    add("contact gait = CPG gait", "≥ 90 % of stepping cells",
        f"{m['same']} of {m['cells']} ({fmt_value(pct, 1 if 89.5 <= pct < 90 else 0)} %)",
        m["cells"] > 0 and m["fraction"] >= 0.9)
    step = stepping_cells(body)
    lands = sum(_lands(r) for r in step)
    low = sorted({_f(r[param]) for r in step if not _lands(r)})
    add("every foot lands every stride", f"touchdowns / stride ≥ {TOUCHDOWNS_MIN:g}, every leg, every stepping cell",
        f"{lands} of {len(step)} cells" + (f" (not at ω_m {', '.join(f'{w:g}' for w in low)})" if low else ""),
        bool(step) and lands == len(step))
    ok = sum(_clears(r) for r in step)
    finite = [c for r in step for c in _legs(r, "swing_clearance_m_") if math.isfinite(c)]
    add("swing clearance", f"≥ {100 * CLEARANCE_MIN:g} cm, every leg, every stepping cell",
        f"{ok} of {len(step)} cells; lowest foot's median peak {fmt_value(100 * min(finite), 1) if finite else '—'} cm",
        bool(step) and ok == len(step))
    sm = contact_in_stance_by_gait(body)
    add("feet down in their phases' stance", "reported: of each foot's ground time, the share in its "
        "phase's stance (1 = only then, 0.5 = unrelated, < 0.5 = inverted)",
        ", ".join(f"{g} {fmt_value(med)} ({fmt_value(lo)}-{fmt_value(hi)})" for g, (med, lo, hi) in sm.items())
        or ("no named gait" if any(k.startswith("contact_in_stance_") for r in body for k in r)
            else "no cell ran (every one fell or diverged)" if body and not any(_alive(r) for r in body)
            else "not in these rows (a sweep stored before this measure)"),
        None)
    # beside the reduced model's own stance fractions (its phases'): a phase under a steady load spends
    # half its cycle in stance, so its bound and pronk sit at 0.5, and its slow trot, whose load rises
    # in stance, up to 0.7; feet that follow those phases are outside the trot's range there
    d = duty_outside(body)

    def spans(rows: Sequence[Row], source: tuple[str, str]) -> str:
        return ", ".join(f"{g} {fmt_value(lo)}-{fmt_value(hi)}" for g, (lo, hi) in duty_ranges(rows, source).items())
    body_spans = spans(body, CONTACT_DUTY)  # "" where no cell has a named contact gait
    add("contact duty factors in animal ranges", "walk > 0.5, trot 0.35-0.6, bound and pronk < 0.5",
        (f"{fmt_value(100 * (1 - d), 0)} % of named contact cells inside ({body_spans}; reduced, by its "
         f"phases: {_reduced_duty(reduced, spans(reduced, PHASE_DUTY))})") if body_spans
        else "no cell with a named contact gait",
        d == 0.0 if body_spans else None)
    # 2. every gait of the reduced model, in bands
    # beside the reduced model's own bands on the same grid: where it has fewer than BAND_MIN points
    # of a gait (its stand and walk on the 0.2 grid), a body that agrees with it cannot have more
    bands = {g: (longest_band(contacts, param, "up", g), longest_band(contacts, param, "down", g)) for g in GAITS}
    own = {g: (longest_band(reduced, param, "up", g), longest_band(reduced, param, "down", g)) for g in GAITS}
    short = [g for g, b in own.items() if min(b) < BAND_MIN]
    # a one-way compare (no return sweep) cannot show what needs both directions: those rows are reported
    one_way = len({r["direction"] for r in body}) < 2
    no_return = "— (a one-way compare has no return sweep)"
    add("bands of ≥ 3 points, both directions", "stand, walk, trot, bound, pronk",
        ", ".join(f"{g} {u}/{dn}" for g, (u, dn) in bands.items())
        + " (reduced: " + ", ".join(f"{g} {u}/{dn}" for g, (u, dn) in own.items())
        + (f"; its own {', '.join(short)} shorter than {BAND_MIN}" if short else "") + ")",
        None if one_way else all(min(b) >= BAND_MIN for b in bands.values()))
    # 3. hysteresis like the reduced model's
    red = transitions_by_pair(transition_table(reduced, param))
    bod = transitions_by_pair(transition_table(contacts, param))
    loops = [("trot", "bound"), ("bound", "pronk")]
    widths = [_f(bod.get(k, {}).get("width")) for k in loops]
    # the reduced model's widths in each seed's own cell: its draws differ by seed too
    add("trot↔bound, bound↔pronk loops", f"each ≥ {HYSTERESIS_MIN:g} ω_m (reduced in brackets)",
        no_return if one_way else " and ".join(_width(w) for w in widths)
        + f" ({' and '.join(_width(_f(red.get(k, {}).get('width'))) for k in loops)})",
        None if one_way else all(math.isfinite(w) and w >= HYSTERESIS_MIN - 1e-9 for w in widths))
    devs, parts = [], []
    for k in loops:
        for way in ("up", "down"):
            r0, b0 = _f(red.get(k, {}).get(way)), _f(bod.get(k, {}).get(way))
            dev = (b0 - r0) / r0 if math.isfinite(r0) and math.isfinite(b0) and r0 else math.nan
            devs.append(dev)
            parts.append(f"{k[0]}→{k[1]} {way} {fmt_value(b0, 1)} ({fmt_value(r0, 1)}, {'—' if not math.isfinite(dev) else f'{100 * dev:+.0f} %'})")
    add("transitions near the reduced ones", f"within {100 * TRANSITION_TOLERANCE:g} % (reduced in brackets)",
        no_return if one_way else "; ".join(parts),
        None if one_way else all(math.isfinite(v) and abs(v) <= TRANSITION_TOLERANCE + 1e-9 for v in devs))
    # 4. agreement, judged from contacts, each direction (one way: the other prints "—")
    ag, ag_cpg = agreement_by_direction(reduced, contacts, param), agreement_by_direction(reduced, body, param)
    add("agreement with the reduced model, by contacts", f"≥ {AGREEMENT_MIN:g} each direction",
        f"up {fmt_value(ag['up'])}, down {fmt_value(ag['down'])} (CPG phases: up {fmt_value(ag_cpg['up'])}, down {fmt_value(ag_cpg['down'])})",
        None if one_way else all(math.isfinite(v) and v >= AGREEMENT_MIN for v in ag.values()))
    # 5. it moves like an animal of its size
    # named stepping gaits: a cell whose feet stand (its CPG stepping) moves by shuffling, not by a gait
    named = [r for r in step if r.get("gait_contacts") not in ("other", "stand")]
    vmin = min((_f(r.get("forward_speed_m_s")) for r in named), default=math.nan)
    add("forward in every stepping gait", "speed > 0 in every named stepping cell",
        f"slowest {fmt_value(vmin, 3)} m/s", math.isfinite(vmin) and vmin > 0)
    tv = trot_speeds(body)
    add("trot speed", f"≥ {TROT_SPEED_BL:g} body length / s",
        f"{fmt_value(min(tv))}-{fmt_value(max(tv))} BL/s (mean {fmt_value(sum(tv) / len(tv))})" if tv else "no trot",
        bool(tv) and min(tv) >= TROT_SPEED_BL)
    # the same bar on the body's best trot (an animal's trot has a slow end too); three decimals,
    # so a 0.998 does not print as a passing 1.00
    fast = fastest_trot(body, param)
    add("fastest trot", f"≥ {TROT_SPEED_BL:g} body length / s in one trot cell at least",
        f"{fmt_value(fast[0], 3)} BL/s (ω_m {fmt_value(fast[1], 1)} {fast[2]})" if fast else "no trot",
        bool(fast) and fast[0] >= TROT_SPEED_BL)
    for (lower, upper), which, label in ((("walk", "trot"), "upper", "walk→trot"), (("trot", "bound"), "lower", "trot→bound")):
        w, fr = _froude_at(contacts, param, lower, upper, which)
        if not math.isfinite(w) and lower == "walk":  # no walk band: the first trot out of stand
            w, fr = _froude_at(contacts, param, "stand", "trot", "upper")
            label = "stand→trot (no walk→trot)"
        add(f"Froude number at {label}", f"Alexander {ALEXANDER_FROUDE.get(label, '≈ 0.5')}",
            f"{fmt_value(fr, 3)} (ω_m {fmt_value(w, 1)})", None)
    n_falls, n_div = falls(body), divergences(body)
    add("no falls", "0", str(n_falls) + (f" ({n_div} diverged)" if n_div else ""), n_falls == 0 and n_div == 0)
    return out
