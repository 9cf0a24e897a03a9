"""``gaitshift reproduce``: every row of the source's table (spec section 4), measured.

Each row prints its id, the measured numbers and a verdict:
- ``reproduced``: the claim holds, with transitions within ``TRANSITION_TOL`` of the source's value;
- ``not reproduced``: the claim does not come out (the numbers say how);
- ``refuted``: the source's own formula or conclusion is wrong; the correct value is given.

Transitions are read off continuation sweeps as the first grid value at which a direction's gait
changes. The source reads its values off plots ("near omega = 2.3"), so a transition counts as at
the source's value when within max(0.15, 20 %) of it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..reduced import stability
from ..analysis.transitions import differing, in_sweep_order, transitions
from ..analysis.gait import display_name, format_phase
from ..output import figures
from ..output.files import ensure_dir, versions, write_csv, write_json, write_text
from ..reduced import kik as kik_mod
from ..reduced.models import get_model
from ..reduced.simulate import ReducedRunner, RunSettings, leg_phases, run_single
from .sweep import continuation, grid, lanes_for


def near(measured: float | None, claimed: float, slack: float = 1e-9) -> bool:
    """Within max(0.15, 20 %) of the source's approximate value (``slack``: grid values' float noise,
    0.45 - 0.3 is 0.15000000000000002)."""
    return measured is not None and abs(measured - claimed) <= max(0.15, 0.2 * abs(claimed)) + slack


@dataclass
class Row:
    id: str
    model: str
    claim: str
    measured: str
    verdict: str

    def line(self) -> str:
        return f"{self.id:3s} {self.model:9s} {self.verdict:15s} {self.measured}"


@dataclass
class SweepResult:
    param: str
    rows: list[dict[str, Any]]

    def direction(self, d: str) -> list[dict[str, Any]]:
        return in_sweep_order(self.rows, self.param, d)

    def transitions(self, d: str) -> list[tuple[float, str, str]]:
        """(value, from gait, to gait) at each change along direction d, in sweep order."""
        return [(t.value, t.before, t.after) for t in transitions(self.rows, self.param, d)]

    def first_reaching(self, d: str, gait: str) -> float | None:
        """The first value, in sweep order, at which the gait appears (None if never)."""
        return next((r[self.param] for r in self.direction(d) if r["gait"] == gait), None)

    def differing(self) -> list[float]:
        return differing(self.rows, self.param)


def _fmt_transitions(ts: Sequence[tuple[float, str, str]]) -> str:
    return ", ".join(f"{a}→{b} @{x:g}" for x, a, b in ts) or "none"


def _ranges(xs: Sequence[float], step: float) -> str:
    if not xs:
        return "none"
    out, start, prev = [], xs[0], xs[0]
    for x in xs[1:]:
        if x - prev > 1.5 * step:
            out.append((start, prev)); start = x
        prev = x
    out.append((start, prev))
    return ", ".join(f"{a:g}–{b:g}" if a != b else f"{a:g}" for a, b in out)


@dataclass(frozen=True)
class ReproduceConfig:
    """What ``reproduce`` runs. ``quick`` trades resolution for time (tests, smoke runs)."""

    seed: int = 0
    quick: bool = False
    settings: RunSettings = field(default_factory=RunSettings)

    @property
    def step(self) -> float:
        return 0.1 if self.quick else 0.05


def _sweep(name: str, param: str, start: float, stop: float, step: float, cfg: ReproduceConfig,
           progress: bool, second: tuple[str, Sequence[float]] | None = None,
           settings: RunSettings | None = None) -> SweepResult:
    model = get_model(name)
    runner = ReducedRunner(model, settings=settings or cfg.settings)
    rows = continuation(runner, param, lanes_for(grid(start, stop, step), True, second),
                        seed=cfg.seed, progress=progress)
    return SweepResult(param, rows)


def reproduce(out: str | Path, cfg: ReproduceConfig = ReproduceConfig(), *, progress: bool = True,
              echo: Callable[[str], None] = print) -> list[Row]:
    out = ensure_dir(out)
    rows: list[Row] = []
    step = cfg.step

    def add(row: Row) -> None:
        rows.append(row)
        echo(row.line())

    # ---- Q1-Q3: single runs from seeded random phases
    quad = get_model("quadruped")
    for rid, omega, claim in (("Q1", 0.6, "walk"), ("Q2", 1.5, "trot"), ("Q3", 3.0, "bound")):
        seeds = range(cfg.seed, cfg.seed + 3)
        results = [run_single(quad, quad.make_params(omega=omega), seed=s, settings=cfg.settings) for s in seeds]
        gaits = [m["gait"] for m, _ in results]
        m0, b0 = results[0]
        phases = " ".join(f"{n} {format_phase(m0[f'phase_{n}'])}" for n in quad.leg_names)
        figures.phases_figure(out / f"fig2_{rid}_omega{omega:g}.png", b0.t, b0.states[0, :, :4], quad.leg_names,
                              f"quadruped ω = {omega:g}: {display_name(m0['gait'])}")
        ok = sum(g == claim for g in gaits) >= 2
        add(Row(rid, "quadruped", f"ω = {omega}: {display_name(claim)}",
                f"ω={omega:g}: {'/'.join(gaits)} (seeds {seeds.start}-{seeds.stop - 1}); v={m0['v']:.3f}, "
                f"f={m0['stride_frequency']:.3f}; relative phase {phases}", "reproduced" if ok else "not reproduced"))

    # ---- Q4-Q7: quadruped omega sweep up and down, and the omega x gamma_x map
    qs = _sweep("quadruped", "omega", 0.1, 5.0, step, cfg, progress)
    write_csv(out / "sweep_quadruped.csv", qs.rows)
    figures.speed_figure(out / "fig4_quadruped_speed.png", qs.rows, "omega", "Quadruped CPG: v(ω)")
    diff = qs.differing()
    hyst_gaits = sorted({(r["gait"]) for r in qs.rows if r["omega"] in diff})
    add(Row("Q4", "quadruped", "hysteresis: up and down sweeps differ over some ω range",
            f"up and down differ at ω ∈ {_ranges(diff, step)} (gaits {', '.join(hyst_gaits)})",
            "reproduced" if len(diff) >= 2 else "not reproduced"))

    map_step, map_top = (0.2, 3.9) if cfg.quick else (0.1, 4.0)  # (the quick grid's last value is 3.9)
    gammas = grid(0.5, 5.0, 0.5 if cfg.quick else 0.25)
    qmap = _sweep("quadruped", "omega", 0.5, map_top, map_step, cfg, progress, second=("gamma_x", gammas),
                  settings=dataclasses.replace(cfg.settings, t_measure=min(cfg.settings.t_measure, 60.0)))
    write_csv(out / "map_quadruped_omega_gamma_x.csv", qmap.rows)
    figures.gait_map_figure(out / "fig3_quadruped_map.png", qmap.rows, "omega", "gamma_x",
                            "Quadruped CPG gaits over ω × γ_x")
    pace = {d: sorted({r["gamma_x"] for r in qmap.rows if r["direction"] == d and r["gait"] == "pace"})
            for d in ("up", "down")}
    pace_pts = {d: sum(1 for r in qmap.rows if r["direction"] == d and r["gait"] == "pace") for d in pace}
    add(Row("Q5", "quadruped", "pace instead of trot in some regions of ω × γ_x",
            f"pace at {pace_pts['up']} up / {pace_pts['down']} down grid points; γ_x ∈ "
            f"{_ranges(pace['up'], gammas[1] - gammas[0])} (up), {_ranges(pace['down'], gammas[1] - gammas[0])} (down)",
            "reproduced" if pace_pts["up"] and pace_pts["down"] else "not reproduced"))

    up = qs.direction("up")
    step_on = next((r["omega"] for r in up if r["gait"] != "stand"), None)
    walk_on = qs.first_reaching("up", "walk")
    trot_on = qs.first_reaching("up", "trot")
    bound_on = qs.first_reaching("up", "bound")
    pronk_on = qs.first_reaching("up", "pronk")
    trot_rows = [r for r in up if r["gait"] == "trot"]
    peak = max(trot_rows, key=lambda r: r["v"]) if trot_rows else None
    # the jump from the last trot to the first bound (a transient 'other' point between is skipped)
    pre = [r for r in trot_rows if bound_on is not None and r["omega"] < bound_on]
    jump = (next(r["v"] for r in up if r["omega"] == bound_on) - pre[-1]["v"]) if bound_on and pre else math.nan
    bound_rows = [r for r in up if r["gait"] == "bound"]
    bound_slope = (np.polyfit([r["omega"] for r in bound_rows], [r["v"] for r in bound_rows], 1)[0]
                   if len(bound_rows) > 2 else math.nan)
    thr_q = stability.standstill_threshold(quad, quad.make_params(omega=0.1))
    checks = [up[0]["gait"] == "stand", near(walk_on, 0.3), near(trot_on, 1.0),
              peak is not None and near(peak["omega"], 2.0) and peak["omega"] < trot_rows[-1]["omega"],
              near(bound_on, 2.3), jump > 0, bound_slope > 0, near(pronk_on, 4.3)]
    add(Row("Q6", "quadruped", "v(ω) up: stand, walk ≈0.3, trot ≈1, v peak ≈2, bound ≈2.3 with a jump, "
            "v rises in bound, all legs together ≈4.3",
            f"stand to ω={up[0]['omega']:g}…, stepping from {step_on} (standstill linearly unstable above "
            f"{thr_q:.3f}), walk from {walk_on}, trot from {trot_on}, trot v peaks {peak['v']:.3f} at ω={peak['omega']:g}, "
            f"bound from {bound_on} (v jumps {jump:+.3f}), bound slope dv/dω={bound_slope:.3f}, "
            f"pronk from {pronk_on}; transitions {_fmt_transitions(qs.transitions('up'))}"
            if peak else f"transitions {_fmt_transitions(qs.transitions('up'))}",
            "reproduced" if all(checks) else "not reproduced"))
    down_t = qs.transitions("down")
    up_t = {(a, b): x for x, a, b in qs.transitions("up")}
    moved = [(x, a, b) for x, a, b in down_t if (b, a) in up_t and abs(up_t[(b, a)] - x) > 1.5 * step]
    # where the pronk itself loses stability (Floquet): a sweep leaves it lower, by its points' finite time
    pronk_edge = stability.in_phase_edge(quad, quad.make_params()).omega
    add(Row("Q7", "quadruped", "ω decreasing: transitions at other ω",
            f"down: {_fmt_transitions(down_t)}; " + "; ".join(
                f"{b}→{a} up @{up_t[(b, a)]:g} vs {a}→{b} down @{x:g}" for x, a, b in moved)
            + f"; the pronk is linearly stable above ω = {pronk_edge:.3f} (Floquet)",
            "reproduced" if moved else "not reproduced"))

    # ---- B1-B2: biped sweep and standstill stability
    biped = get_model("biped")
    bs = _sweep("biped", "omega", 0.1, 4.0, step, cfg, progress)
    write_csv(out / "sweep_biped.csv", bs.rows)
    figures.speed_figure(out / "fig4_biped_speed.png", bs.rows, "omega", "Biped CPG: v(ω)")
    b_walk, b_hop = bs.first_reaching("up", "walk"), bs.first_reaching("up", "hop")
    b_up = bs.direction("up")
    hop_edge = stability.in_phase_edge(biped, biped.make_params()).omega
    add(Row("B1", "biped", "stand at small ω, walk from ≈1, both legs together ≈2.5",
            f"up: {_fmt_transitions(bs.transitions('up'))}; down: {_fmt_transitions(bs.transitions('down'))}; "
            f"the hop is linearly stable above ω = {hop_edge:.3f} (Floquet)",
            "reproduced" if b_up[0]["gait"] == "stand" and near(b_walk, 1.0) and near(b_hop, 2.5)
            else "not reproduced"))

    pb = biped.make_params(omega=0.5)
    thr = stability.standstill_threshold(biped, pb)
    eig = stability.standstill_eigenvalues(biped, pb)
    src = stability.source_eigenvalues(pb)
    sims = [stability.simulated_growth(biped, dataclasses.replace(pb, omega=thr * f)) for f in (0.97, 1.03)]
    omegas = np.linspace(0.05, 0.999, 120)
    num_max = [stability.standstill_eigenvalues(biped, dataclasses.replace(pb, omega=w))[0].real for w in omegas]
    src_max = [stability.source_eigenvalues(dataclasses.replace(pb, omega=w)).real.max() for w in omegas]
    figures.eigenvalue_figure(out / "fig_biped_stability.png", omegas, np.array(num_max), np.array(src_max),
                              thr, pb.m / 2)
    fmt = lambda z: " ".join(f"{complex(x).real:+.4f}{complex(x).imag:+.4f}i" for x in z)  # noqa: E731
    add(Row("B2", "biped", "eigenvalues (6); standstill stable iff ω < m/2 = 1.0",
            f"at ω=0.5 numerical λ = {fmt(eig)}; Eq. (6) λ = {fmt(src)}; standstill loses stability at "
            f"ω = {thr:.4f}, not m/2 = {pb.m / 2:g} (simulation: {sims[0].outcome} at {sims[0].omega:.3f}, rate "
            f"{sims[0].rate:+.4f}; {sims[1].outcome} at {sims[1].omega:.3f}, rate {sims[1].rate:+.4f}); "
            f"the sweep first walks at ω = {b_walk}",
            "refuted" if abs(thr - pb.m / 2) > 1e-3 else "reproduced"))

    # ---- K1-K4: KIK
    kik = get_model("kik")
    m_k, b_k = run_single(kik, kik.make_params(), seed=cfg.seed, settings=cfg.settings)
    m_leg, _ = run_single(kik, kik.make_params(phase_source="leg"), seed=cfg.seed, settings=cfg.settings)
    figures.phases_figure(out / "fig5_kik.png", b_k.t, leg_phases(kik, kik.make_params(), b_k.states[0]),
                          kik.leg_names, f"KIK (hip-sway phase): {m_k['gait']}")
    sustained = m_k["gait"] == "walk" and m_k["X_amp"] > 0.05
    add(Row("K1", "KIK", "a biped gait emerges with the defaults",
            f"hip-sway phase: {m_k['gait']}, relative phase R {format_phase(m_k['phase_R'])}, X_amp {m_k['X_amp']:.3f}, "
            f"v {m_k['v']:.4f}, f {m_k['stride_frequency']:.3f}; alternative leg-own phase: {m_leg['gait']}, "
            f"relative phase R {format_phase(m_leg['phase_R'])} (locking {m_leg['locking_R']:.2f}), "
            f"X_amp {m_leg['X_amp']:.3g}, v {m_leg['v']:.3g}", "reproduced" if sustained else "not reproduced"))
    ks = _sweep("kik", "k", 0.1, 3.0, step, cfg, progress)
    write_csv(out / "sweep_kik.csv", ks.rows)
    figures.kik_figure(out / "fig6_kik.png", ks.rows)
    kup = [r for r in ks.direction("up") if r["gait"] == "walk"]
    peaks, k2_rows = _k2_map(cfg, progress)
    write_csv(out / "k2_phase_definitions.csv", k2_rows)
    figures.k2_map_figure(out / "fig_k2_phase_definitions.png", peaks, k2_rows, K2_CLAIM, max(0.15, 0.2 * K2_CLAIM))
    add(_k2_row(peaks, cfg))
    amps = np.array([r["X_amp"] for r in kup])
    kk = np.array([r["k"] for r in kup])
    dec = float(np.mean(np.diff(amps) < 0)) if len(amps) > 1 else math.nan
    amp_peak = float(kk[np.argmax(amps)]) if len(amps) else math.nan
    add(Row("K3", "KIK", "X_amp decreases as k grows",
            f"X_amp falls over {100 * dec:.0f}% of steps; max {amps.max():.3f} at k = {amp_peak:g}, "
            f"{amps[-1]:.3f} at k = {kk[-1]:g}" if len(amps) else "no walking",
            "reproduced" if len(amps) and dec >= 0.9 else "not reproduced"))
    k_gaits = sorted({r["gait"] for r in ks.rows})
    walk_range = [r["k"] for r in ks.direction("up") if r["gait"] == "walk"]
    dv = max((abs(u["v"] - d["v"]) for u in ks.direction("up") for d in ks.direction("down") if u["k"] == d["k"]),
             default=math.nan)
    k_diff = ks.differing()
    add(Row("K4", "KIK", "no bifurcation as k changes",
            f"gaits {', '.join(k_gaits)}; walk over k ∈ {_ranges(walk_range, step)}; up/down differ at "
            f"{_ranges(k_diff, step)}; max |v_up − v_down| = {dv:.2e}; transitions up "
            f"{_fmt_transitions(ks.transitions('up'))}",
            # one onset at small k (the sway is overdamped below k = 1/4: gamma/(2 sqrt k) > 1) is not
            # a gait bifurcation; hysteresis or a second transition would be
            "reproduced" if not k_diff and len(ks.transitions("up")) <= 1 else "not reproduced"))

    _report(out, rows, cfg)
    return rows


K2_CLAIM = 1.0
"""The source's k at which v(k) peaks (K2)."""


def _k2_step_deg(cfg: ReproduceConfig) -> int:
    return 45 if cfg.quick else 15  # both include the default offset, 225 deg


def _k2_map(cfg: ReproduceConfig, progress: bool) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """v(k) for every KIK phase definition: both phase sources, offsets delta over a full turn.

    Returns one summary per definition (sustained walking range, the peak of v(k), whether it is
    interior) and the sweep rows behind it. Sweeps go up only (K4: no hysteresis in k).
    """
    kik = get_model("kik")
    degs = list(range(0, 360, _k2_step_deg(cfg)))
    offsets = [math.radians(d) for d in degs]
    peaks: list[dict[str, Any]] = []
    table: list[dict[str, Any]] = []
    for source in kik_mod.PHASE_SOURCES:
        runner = ReducedRunner(kik, kik.make_params(phase_source=source), cfg.settings)
        rows = continuation(runner, "k", lanes_for(grid(0.1, 3.0, cfg.step), False, ("phase_offset", offsets)),
                            seed=cfg.seed, progress=progress)
        for deg, off in zip(degs, offsets):
            rs = sorted((r for r in rows if r["phase_offset"] == off), key=lambda r: r["k"])
            for r in rs:
                # a sustained gait: antiphase walk with a sway well above the perturbation noise
                table.append({"phase_source": source, "offset_deg": deg, "k": r["k"], "gait": r["gait"],
                              "v": r["v"], "X_amp": r.get("X_amp"),
                              "sustained": r["gait"] == "walk" and r.get("X_amp", 0.0) > 0.05})
            walk = [t for t in table[-len(rs):] if t["sustained"]]
            best = max(walk, key=lambda t: t["v"]) if walk else None
            peaks.append({"phase_source": source, "offset_deg": deg,
                          "k_from": walk[0]["k"] if walk else None, "k_to": walk[-1]["k"] if walk else None,
                          "peak_k": best["k"] if best else None, "peak_v": best["v"] if best else None,
                          "interior": bool(best and walk[0]["k"] < best["k"] < walk[-1]["k"]),
                          "diverged": any(r["gait"] == "diverged" for r in rs),
                          "diverged_k": [r["k"] for r in rs if r["gait"] == "diverged"],
                          "x_amp_falls": bool(walk) and all(b["X_amp"] < a["X_amp"] for a, b in zip(walk, walk[1:]))})
    return peaks, table


def _k2_row(peaks: Sequence[dict[str, Any]], cfg: ReproduceConfig) -> Row:
    """K2 decided over the family of phase definitions (README, "K2")."""
    step = _k2_step_deg(cfg)
    default_deg = round(math.degrees(kik_mod.KIKParams().phase_offset)) % 360
    default = next(q for q in peaks if q["phase_source"] == "hip" and q["offset_deg"] == default_deg)
    hip = [q for q in peaks if q["phase_source"] == "hip" and q["peak_k"] is not None]
    legs = [q for q in peaks if q["phase_source"] == "leg" and q["peak_k"] is not None]
    hits = [q for q in hip + legs if q["interior"] and near(q["peak_k"], K2_CLAIM)]
    default_hit = default["interior"] and near(default["peak_k"], K2_CLAIM)
    parts = []
    if default["peak_k"] is not None:
        parts.append(f"default hip-sway phase (δ = {default_deg}° = −3π/4): v peaks {default['peak_v']:.4f} at k = "
                     f"{default['peak_k']:g}, one interior maximum (walking k ∈ {default['k_from']:g}–{default['k_to']:g})")
    inner = [q["peak_k"] for q in hip if q["interior"]]
    edge = [q["offset_deg"] for q in hip if not q["interior"]]
    parts.append(f"over θ₁ = φ + δ, δ every {step}°: the hip-sway phase sustains a gait for δ ∈ "
                 f"{_ranges(sorted(q['offset_deg'] for q in hip), step)}°"
                 + (f", interior peak at k = {min(inner):g}–{max(inner):g}" if inner else "")
                 + (f" (v only rises at δ = {', '.join(f'{d}°' for d in edge)})" if edge else "")
                 if hip else "no hip-sway offset sustains a gait")
    diverged = sorted(q["offset_deg"] for q in peaks if q["phase_source"] == "hip" and q["diverged"])
    if diverged:
        ks = sorted({k for q in peaks if q["phase_source"] == "hip" and q["diverged"] for k in q["diverged_k"]})
        parts.append(f"δ ∈ {_ranges(diverged, step)}° diverge at k = {', '.join(f'{k:g}' for k in ks)} (the lane "
                     "then restarts from fresh phases)")
    if hits:
        hit_text = ", ".join(f"δ = {q['offset_deg']}° ({q['phase_source']}): k = {q['peak_k']:g}"
                             + (", X_amp falling at every step (K3)" if q["x_amp_falls"] else "") for q in hits)
        parts.append(f"peak near k ≈ 1 for {hit_text}")
    else:
        parts.append("no definition peaks near k ≈ 1")
    leg_ks = sorted({q["peak_k"] for q in legs})
    parts.append(f"each leg's own phase sustains a gait at {len(legs)} of "
                 f"{sum(q['phase_source'] == 'leg' for q in peaks)} offsets"
                 + (f", v rising to the end of its range (peak k = {', '.join(f'{k:g}' for k in leg_ks)})" if legs else ""))
    only = ", ".join(f"{q['offset_deg']}°" for q in hits)
    if hits and not default_hit:
        parts.append(f"K2 holds only under δ = {only}")
    # the default definition decides whether it is reproduced: picking the offset that fits the claim
    # would fit the definition to the claim (README, "K2"); which offsets would fit is in the measured
    # text, and with none at all the claim is refuted
    verdict = "reproduced" if default_hit else "not reproduced" if hits else "refuted"
    return Row("K2", "KIK", "v(k) rises, peaks near k ≈ 1.0, then falls", "; ".join(parts), verdict)


def _report(out: Path, rows: Sequence[Row], cfg: ReproduceConfig) -> None:
    lines = ["# gaitshift reproduce", "",
             "Every row of the source's table (spec section 4), measured. Verdicts: reproduced / not "
             "reproduced / refuted (the source is wrong; the correct value is given).", "",
             "| id | model | source's claim | measured | verdict |", "|---|---|---|---|---|"]
    lines += [f"| {r.id} | {r.model} | {r.claim} | {r.measured} | {r.verdict} |" for r in rows]
    lines += ["", "## Figures", ""]
    lines += [f"![{p.stem}]({p.name})" for p in sorted(out.glob("*.png"))]
    lines += ["", "## Run", "", f"- config: `{dataclasses.asdict(cfg)}`",
              f"- versions: `{versions()}`"]
    write_text(out / "report.md", "\n".join(lines) + "\n")
    write_json(out / "reproduce.json", {"config": dataclasses.asdict(cfg), "versions": versions(),
                                        "rows": [dataclasses.asdict(r) for r in rows]})
