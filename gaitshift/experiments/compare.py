"""``gaitshift compare``: the reduced and the embodied model swept on the same grid, side by side.

Time-scale mapping: the body's controller integrates d(theta)/dt = sigma * (omega_m - N cos theta)
(sigma in 1/s), so one unit of reduced time is 1/sigma seconds of body time and the body's phase
speed is omega_rad_s = sigma * omega_m. sigma is chosen so that the body's trunk modes, measured by
impulse responses and mapped to reduced time (omega_n / sigma), sit at the reduced springs' sqrt(k)
(docs/embodied.md). Both sweeps run on the grid of omega_m; tables and figures carry the raw axes too
(reduced omega in inverse model time, body omega in rad/s).
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..analysis.compare import SPRING_CHANNELS, by_contacts, seed_summary, summarize
from ..analysis.fidelity import fmt_value
from ..analysis.transitions import in_sweep_order
from ..analysis.gait import display_name
from ..errors import GaitshiftError
from ..output import figures
from ..output.files import ensure_dir, versions, write_csv, write_json, write_text
from ..reduced.models import get_model
from ..reduced.simulate import ReducedRunnerSpec, RunSettings
from .embodied_runner import EmbodiedRunnerSpec, spec_identity, threads_for
from .executor import SweepJob, run_sweep, run_sweeps, store_path
from .store import PointStore
from .sweep import check_loop, grid, lanes_for, loop_identity, sweep_directions

BODIES = ("quadruped", "biped")


@dataclass(frozen=True)
class CompareConfig:
    body: str = "quadruped"
    param: str = "omega"
    start: float = 0.3
    stop: float = 4.5
    step: float = 0.3
    both_directions: bool = True
    loop: bool = False
    """Each down sweep continues from its up sweep's end state (a hysteresis loop, like the ramp
    episode) instead of starting fresh at the top; both models are swept the same way."""
    seeds: tuple[int, ...] = (0,)
    """Seeds of the random initial phases and perturbations, each a sweep pair of its own: the first
    gives the figures, recordings and diagrams (folders reduced/, embodied/), each further one its
    tables (seed<N>/reduced/, seed<N>/embodied/); the report states issue 13's measures for each."""
    perturbation: float = 1e-2
    segment_duration: float = 20.0
    slow_duration: float = 40.0
    reduced_settings: RunSettings = field(default_factory=RunSettings)
    overrides: dict[str, Any] = field(default_factory=dict)
    """EpisodeConfig fields held fixed for the body (feedback, gains, ...)."""
    recordings: int = 3
    """Episodes recorded side by side (body + reduced, one .rrd each): one per gait of the body's up sweep."""
    recording_duration: float = 10.0
    fresh_starts: int = 10
    """Fresh starts per omega_m (seeds 0 .. N-1) at five omega_m across the grid
    (``fresh_start_omegas``), each held ``fresh_duration`` s from the home pose and random phases:
    whether the body stands through a start, not only through a sweep's continued points (issue 13,
    point 5: 5 omega_m x 10 seeds x 30 s); 0: none."""
    fresh_duration: float = 30.0

    def __post_init__(self) -> None:
        if self.body not in BODIES:
            raise GaitshiftError(f"unknown body {self.body!r}; valid: {', '.join(BODIES)}")
        if self.param != "omega":
            raise GaitshiftError("compare sweeps omega, the one parameter both models share by meaning")
        for name in ("segment_duration", "slow_duration"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise GaitshiftError(f"{name} must be positive, got {v}")
        check_loop(self.both_directions, self.loop)
        if not (isinstance(self.fresh_starts, int) and self.fresh_starts >= 0):
            raise GaitshiftError(f"--fresh-starts must be a whole number >= 0, got {self.fresh_starts!r}")
        if not (math.isfinite(self.fresh_duration) and self.fresh_duration > 0):
            raise GaitshiftError(f"--fresh-duration must be a positive number of seconds, got {self.fresh_duration}")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise GaitshiftError(f"--seed needs one or more different seeds, got {' '.join(map(str, self.seeds))}")

    @property
    def seed(self) -> int:
        """The first seed: the one of the figures, recordings and diagrams."""
        return self.seeds[0]


FRESH_QUANTILES = (0.1, 0.3, 0.5, 0.7, 0.9)
"""Where across the grid's span the fresh starts are made (each at the nearest grid value)."""


def fresh_start_omegas(values: tuple[float, ...]) -> tuple[float, ...]:
    """Five grid values spread over the grid (the nearest to each of FRESH_QUANTILES of its span,
    ascending; fewer on a grid of fewer values): on the compare grid 0.2-5, 0.6, 1.6, 2.6, 3.6 and
    4.6, in the reduced model's walk, trot, bound (two) and pronk going up."""
    lo, hi = min(values), max(values)
    picked = {min(values, key=lambda v: (abs(v - (lo + q * (hi - lo))), v)) for q in FRESH_QUANTILES}
    return tuple(sorted(picked))


def _fresh_configs(cfg: "CompareConfig", values: tuple[float, ...]) -> list[Any]:
    from .episode import make_config
    try:
        return [make_config(model=cfg.body, omega=w, duration=cfg.fresh_duration, seed=s, record=False,
                            **cfg.overrides)
                for w in fresh_start_omegas(values) for s in range(cfg.fresh_starts)]
    except GaitshiftError as exc:
        raise GaitshiftError(f"the fresh starts (--fresh-duration {cfg.fresh_duration:g}): {exc}") from None


def _fresh_outcome(m: dict[str, Any]) -> str:
    """A start's contact gait, or what ended it (as a sweep's rows name a fall or a divergence)."""
    return "fell" if m["fell"] else "diverged" if m["diverged"] else str(m["gait_contacts"] or "other")


def _fresh_starts(configs: list[Any], threads: int) -> dict[str, Any]:
    """Falls and divergences of the fresh starts (one batch, in this process: seconds, not stored),
    and each omega_m's contact gaits."""
    from collections import Counter
    from .engine import run_batch
    results = run_batch(configs, [None] * len(configs), nthread=threads)
    by: dict[float, list[dict[str, Any]]] = {}
    for c, r in zip(configs, results):
        by.setdefault(float(c.omega), []).append(r.metrics)
    rows = [{"omega": w, "starts": len(ms), "fell": sum(bool(m["fell"]) for m in ms),
             "diverged": sum(bool(m["diverged"]) for m in ms),
             "gaits_contacts": dict(sorted(Counter(_fresh_outcome(m) for m in ms).items()))}
            for w, ms in sorted(by.items())]
    return {"duration": float(configs[0].duration), "seeds": sorted({c.seed for c in configs}),
            "starts": len(configs), "fell": sum(r["fell"] for r in rows), "diverged": sum(r["diverged"] for r in rows),
            "by_omega": rows}


def matched_durations(body: str, overrides: dict[str, Any], settings: RunSettings) -> tuple[float, float]:
    """Seconds per body point that hold as much model time as a reduced point does: (t_transient +
    t_measure) / sigma, at least the sweeps' 20 s (40 s below omega_m 0.9). Quadruped (sigma 7.913):
    25.3 / 40 s; biped (sigma 4): 50 / 50 s. At 20 s the biped's points held 80 model time
    units against the reduced model's 200, too short for a near-threshold walk or hop to settle."""
    from .episode import make_config
    sigma = make_config(model=body, **overrides).sigma
    matched = (settings.t_transient + settings.t_measure) / sigma
    return max(20.0, round(matched, 6)), max(40.0, round(matched, 6))


COMPARE_DECIDED = {"omega": "the sweep (--from/--to/--step)", "duration": "--duration / --slow-duration",
                   "seed": "--seed", "record": "compare", "model": "the body argument"}


def seed_dir(out: Path, seed: int, first: int) -> Path:
    """Where a compare report keeps one seed's reduced/ and embodied/ tables: the first seed's in
    the report folder itself (it gives the figures), each further seed's in seed<N>/."""
    return out if seed == first else out / f"seed{seed}"


def _fresh_lines(f: dict[str, Any]) -> list[str]:
    """The fresh starts: how many fell or diverged, and what each omega_m's feet showed."""
    seeds = f["seeds"]
    span = f"seeds {seeds[0]}–{seeds[-1]}" if len(seeds) > 1 else f"seed {seeds[0]}"
    omegas = ", ".join(f"{r['omega']:g}" for r in f["by_omega"])
    head = (f"**Fresh starts** (the home pose and random phases, {span}, {f['duration']:g} s each, at ω_m "
            f"{omegas}): **{f['fell']} of {f['starts']} fell**"
            + (f", {f['diverged']} diverged" if f["diverged"] else "") + ". Contact gaits:")
    return [head, ""] + [f"- ω_m {r['omega']:g}: " + ", ".join(f"{display_name(g)} {n}" for g, n in r["gaits_contacts"].items())
                         for r in f["by_omega"]] + [""]


def _diverged(s: dict[str, Any]) -> str:
    """' Diverged: N.' where some body point's simulation diverged (an outcome, not a gait)."""
    return f" Diverged: {s['diverged']}." if s.get("diverged") else ""


def run_compare(out: str | Path, cfg: CompareConfig, *, executor: str = "serial", workers: int | None = None,
                scheduler: str | None = None, progress: bool = True,
                echo: Callable[[str], None] = print, allow_large: bool = False) -> dict[str, Any]:
    """Both sweeps, the summary, figures and report. Every setting, both sweeps' sizes and the
    output folder are checked before anything is created or run."""
    import os
    from ..output.files import check_out_folder
    from .episode import make_config
    from .executor import (EXECUTORS, check_embodied_cost, check_memory, check_reduced_cost, check_resolution,
                           check_size)
    for k, use in COMPARE_DECIDED.items():
        if k in cfg.overrides:
            raise GaitshiftError(f"--set {k}=... is decided by {use}; use that instead")
    if executor not in EXECUTORS:
        raise GaitshiftError(f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    if executor == "dask" and not scheduler:
        raise GaitshiftError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    make_config(model=cfg.body, **cfg.overrides)  # bad body settings fail before any work
    if not (math.isfinite(cfg.perturbation) and cfg.perturbation >= 0):
        raise GaitshiftError(f"perturbation must be a finite number >= 0, got {cfg.perturbation}")
    values = grid(cfg.start, cfg.stop, cfg.step)
    lanes = lanes_for(values, cfg.both_directions, loop=cfg.loop)
    model = get_model(cfg.body)
    base = model.make_params()
    for v in (values[0], values[-1]):
        check_resolution(model, model.make_params(base, omega=v), cfg.reduced_settings.dt)
    check_reduced_cost(cfg.reduced_settings, len(lanes), len(values), len(model.state_names), allow_large,
                       what="the reduced sweep")
    bspec = EmbodiedRunnerSpec(cfg.body, cfg.segment_duration, cfg.slow_duration, overrides=dict(cfg.overrides),
                               nthread=threads_for(executor, workers))
    check_embodied_cost(bspec, lanes, "omega", workers or os.cpu_count() or 1, allow_large,
                        what="the embodied sweep", sweeps=len(cfg.seeds))
    fresh = _fresh_configs(cfg, values)  # each config checked here, before any folder
    if fresh:
        check_size(f"the fresh starts: {len(fresh)} x {cfg.fresh_duration:g} s of body time",
                   len(fresh) * cfg.fresh_duration, "embodied_sim_s", allow_large, unit=" s")
        check_memory(f"the fresh starts, one batch of {len(fresh)}", len(fresh) * fresh[0].preflight()["bytes"],
                     allow_large)
    out = check_out_folder(out, "compare")
    rspec = ReducedRunnerSpec(model.name, base, cfg.reduced_settings)
    # the reduced sweeps first (one compiled batch each, seconds); then every seed's body sweep on one
    # pool of workers, so a loop (one unit of work per seed) does not leave the other cores idle
    reduced_tables: dict[int, list[dict[str, Any]]] = {}
    reduced_jobs: list[tuple[int, SweepJob]] = []
    body_jobs: list[tuple[SweepJob, list]] = []
    for seed in cfg.seeds:
        where = seed_dir(out, seed, cfg.seed)
        common = {"values": values, "both_directions": cfg.both_directions, "seed": seed,
                  "perturbation": cfg.perturbation, **loop_identity(cfg.loop)}
        reduced_jobs.append((seed, SweepJob(rspec, "omega", seed, cfg.perturbation, store_path(where / "reduced"),
                                            {**common, "model": model.name,
                                             "settings": dataclasses.asdict(cfg.reduced_settings)})))
        body_jobs.append((SweepJob(bspec, "omega", seed, cfg.perturbation, store_path(where / "embodied"),
                                   {**common, "spec": spec_identity(bspec)}), lanes))
    # every store another compare left is refused before any sweep runs (so no table is rewritten)
    for job in [j for _, j in reduced_jobs] + [j for j, _ in body_jobs]:
        PointStore.check(job.store_dir, job.identity)
    out = ensure_dir(out)
    in_phase = _in_phase(model, base, cfg.reduced_settings)  # seconds; before the sweeps, so it cannot lose them
    for seed, rjob in reduced_jobs:
        reduced_tables[seed] = run_sweep(rjob, lanes, executor="serial", progress=progress)
        write_csv(seed_dir(out, seed, cfg.seed) / "reduced" / "sweep.csv", reduced_tables[seed])
    bodies = run_sweeps(body_jobs, executor=executor, workers=workers, scheduler=scheduler, progress=progress)
    tables: dict[int, tuple[list[dict[str, Any]], list[dict[str, Any]]]] = {}
    for seed, body in zip(cfg.seeds, bodies):
        write_csv(seed_dir(out, seed, cfg.seed) / "embodied" / "sweep.csv", body)
        tables[seed] = (reduced_tables[seed], body)

    reduced, body = tables[cfg.seed]
    summary = summarize(reduced, body)
    by_seed = {str(seed): seed_summary(r, b) for seed, (r, b) in tables.items()}
    sigma = float(body[0]["sigma"]) if body else math.nan
    # the recordings and diagrams are made again each time, named after what they show: an earlier
    # run's in this folder (another ω, another gait) would sit beside them unlisted
    for stale in [*out.glob("episode_*.rrd"), *out.glob("diagram_omega*.png")]:
        stale.unlink()
    summary["recordings"] = _recordings(out, cfg, model, body, sigma) if cfg.recordings else []
    summary["diagrams"] = _diagrams(out, cfg, reduced) if cfg.recordings else []
    summary["in_phase"] = in_phase
    if fresh:
        echo(f"fresh starts: {len(fresh)} of {cfg.fresh_duration:g} s")
        summary["fresh_starts"] = _fresh_starts(fresh, threads_for("serial", workers))
    write_json(out / "summary.json", {"config": dataclasses.asdict(cfg), "sigma": sigma, "summary": summary,
                                      "seeds": by_seed, "versions": versions()})
    _figures(out, cfg, model.leg_names, reduced, body)
    _report(out, cfg, sigma, summary, by_seed)
    echo(f"agreement {summary['agreement']:.2f} over {len(reduced)} grid points; report {out / 'report.md'}")
    return summary


def _in_phase(model: Any, params: Any, settings: RunSettings) -> dict[str, Any]:
    """Where the reduced model's in-phase orbit (pronk, hop) is linearly stable, and the model time a
    sweep point holds: a gait that grows slowly near its edge shows only below it on a grid."""
    from ..reduced import stability
    found = stability.in_phase_edge(model, params)
    return {"gait": stability.IN_PHASE_GAIT[model.legs], "stable_above": found.omega, "grows_below": found.grows_below,
            "point_model_time": settings.t_transient + settings.t_measure}


def _chosen(body: list[dict[str, Any]], n: int) -> list[tuple[str, float]]:
    """(gait, omega) at the middle of each named gait's band in the body's up sweep (a one-way
    compare from the top: its down sweep), up to n; of the band's cells, those the other direction
    reads as the same gait where there are any: the recordings and diagrams start fresh, and inside
    a hysteresis loop a fresh start may settle in the other gait."""
    bands: dict[str, list[float]] = {}
    way = "up" if any(r["direction"] == "up" for r in body) else "down"
    back = {round(float(r["omega"]), 6): r["gait"] for r in body if r["direction"] != way}
    for r in in_sweep_order(body, "omega", way):
        if r["gait"] not in ("stand", "other", "fell", "diverged"):
            bands.setdefault(r["gait"], []).append(float(r["omega"]))
    out = []
    for g, ws in list(bands.items())[:n]:
        both = [w for w in ws if back.get(round(w, 6)) == g]
        pick = both or ws
        out.append((g, pick[len(pick) // 2]))
    return out


def _recordings(out: Path, cfg: CompareConfig, model: Any, body: list[dict[str, Any]], sigma: float) -> list[str]:
    """One .rrd per chosen omega: the body's episode and the reduced run on one timeline.

    Reduced time is mapped to body seconds (t / sigma) and starts with the episode; both start from
    their own seeded random phases, so what is compared is the settled pattern, not the phase.
    """
    from ..reduced.simulate import run_single
    from .episode import make_config, run_episode
    from .media import write_episode_recording
    paths = []
    for _band, omega in _chosen(body, cfg.recordings):
        ecfg = make_config(model=cfg.body, omega=omega, duration=cfg.recording_duration, seed=cfg.seed,
                           **cfg.overrides)
        episode = run_episode(ecfg)
        params = model.make_params(omega=omega)
        t_span = cfg.recording_duration * sigma
        settings = RunSettings(t_transient=0.0, t_measure=round(t_span / 0.05) * 0.05, dt=0.01, sample_dt=0.05)
        _, batch = run_single(model, params, seed=cfg.seed, settings=settings)
        theta = batch.states[0, :, : len(model.leg_names)]
        loads = np.stack([model.loads_of(s, params) for s in batch.states[0]])
        reduced = {"theta": theta, "sin_theta": np.sin(theta), "model_loads": loads}
        for i, name in enumerate(model.state_names):
            if name in ("g_x", "g_y", "psi"):
                reduced[name] = batch.states[0, :, i]
        # named after the gait the recorded (fresh) episode itself shows by its feet, not the band's
        own = episode.metrics.get("gait_contacts") or episode.metrics.get("gait_cpg") or "other"
        path = out / f"episode_{own}_omega{omega:g}.rrd"
        write_episode_recording(path, dataclasses.asdict(ecfg), episode.trajectory, reduced=reduced,
                                reduced_times=batch.t / sigma)
        paths.append(path.name)
    return paths


def _diagrams(out: Path, cfg: CompareConfig, reduced: list[dict[str, Any]]) -> list[str]:
    """Hildebrand gait diagrams, body (contacts) beside reduced (phases), at the middle of each of
    the reduced model's gait bands going up (one per gait, walk ... pronk)."""
    from .diagrams import gait_diagrams
    omegas = [w for _, w in _chosen(reduced, 5)]
    files = gait_diagrams(out, cfg.body, omegas, seed=cfg.seed, duration=cfg.recording_duration,
                          overrides=cfg.overrides)
    return [f.name for f in files]


def _figures(out: Path, cfg: CompareConfig, legs: tuple[str, ...], reduced: list[dict], body: list[dict]) -> None:
    figures.gait_bands_figure(out / "gaits.png", {"reduced": reduced, "embodied (CPG phases)": body,
                                                  "embodied (foot contacts)": by_contacts(body)}, "omega",
                              f"{cfg.body}: gaits, reduced vs embodied")
    figures.compare_speed_figure(out / "speed.png", reduced, body, "omega", "forward_speed_body_lengths_s",
                                 f"{cfg.body}: speed (reduced v; body in body lengths / s)")
    figures.relative_phase_figure(out / "phases.png", {"reduced": (reduced, "phase_"), "embodied": (body, "phase_cpg_")},
                                  "omega", legs, f"{cfg.body}: relative phases")
    figures.contact_in_stance_figure(out / "stance.png", body, "omega", legs,
                                     f"embodied {cfg.body}: are the feet down in their phases' stance?")
    figures.cot_figure(out / "cot.png", body, "forward_speed_m_s", "cost_of_transport",
                       f"embodied {cfg.body}: cost of transport by gait")


def _measures_table(by_seed: dict[str, dict[str, Any]]) -> list[str]:
    """Issue 13's measures, one column per seed (✓ met, ✗ not, blank: reported only), and how many
    of the seeds that judge it meet each: a seed's measures are draws, so a change is judged by the
    counts."""
    seeds = list(by_seed)
    first = by_seed[seeds[0]]["measures"]
    mark = {True: "✓ ", False: "✗ ", None: ""}
    lines = ["| measure | wanted | seeds met | " + " | ".join(f"seed {k}" for k in seeds) + " |",
             "|---|---|---|" + "---|" * len(seeds)]
    for i, m in enumerate(first):
        cells = [by_seed[k]["measures"][i] for k in seeds]
        judged = [c for c in cells if c["met"] is not None]
        met = f"{sum(bool(c['met']) for c in judged)} of {len(judged)}" if judged else ""
        lines.append(f"| {m['measure']} | {m['wanted']} | {met} | "
                     + " | ".join(mark[c["met"]] + c["measured"] for c in cells) + " |")
    return lines


def _echo_table(echo: list[dict[str, Any]]) -> list[str]:
    channels = [ch for ch in SPRING_CHANNELS if any(ch in e["rms_ratio"] for e in echo)]

    def cell(e: dict[str, Any], ch: str) -> str:
        r, c = e["rms_ratio"].get(ch), e["correlation"].get(ch)
        return "—" if r is None or c is None else f"{r:.2f} / {c:+.2f}"
    lines = ["## The trunk read-out against the springs", "",
             "Eq. (2)'s springs driven by the body's own CPG phases, against the g the body fed its "
             "oscillator (seed above; median over the cells of each contact gait): RMS ratio / "
             "correlation. 1 / +1 = the body's trunk is the reduced model's spring for those phases; a "
             "ratio under 1 forces the oscillator less than the spring would.", "",
             "| gait (contacts) | cells | " + " | ".join(channels) + " |",
             "|---|---|" + "---|" * len(channels)]
    lines += [f"| {display_name(e['gait'])} | {e['cells']} | " + " | ".join(cell(e, ch) for ch in channels) + " |"
              for e in echo]
    return lines + [""]


def _report(out: Path, cfg: CompareConfig, sigma: float, s: dict[str, Any],
            by_seed: dict[str, dict[str, Any]]) -> None:
    def fmt(x: float) -> str:
        return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"
    def up_only(x: float) -> str:  # the up sweep's share, beside both directions'
        return f" (up only: {x:.2f})" if cfg.both_directions else ""

    first, back = sweep_directions(grid(cfg.start, cfg.stop, cfg.step))
    end = "bottom" if first == "down" else "top"
    protocol = (f"a loop: each {back} sweep continues from its {first} sweep's end state" if cfg.loop
                else f"each {back} sweep starts fresh at the {end}")
    ways = f"{first} and {back} ({protocol})" if cfg.both_directions else f"{first} only (no return sweep)"
    lines = [f"# Embodied vs reduced {cfg.body}", "",
             f"Grid: ω_m = {cfg.start:g} … {cfg.stop:g} by {cfg.step:g}, {ways}; "
             f"body at ω = σ·ω_m rad/s "
             f"with σ = {sigma:g} 1/s (one reduced time unit = {1 / sigma:.3f} s of body time). Body points: "
             f"{cfg.segment_duration:g} s ({cfg.slow_duration:g} s below ω_m 0.9), metrics from the second half.", "",
             f"**Agreement** (fraction of grid points{', both directions,' if cfg.both_directions else ''} where "
             f"both models give the same gait), the body judged by its foot contacts: "
             f"**{s['agreement_contacts']:.2f}**{up_only(s['agreement_contacts_up'])}; by its CPG phases: "
             f"**{s['agreement']:.2f}**{up_only(s['agreement_up'])}. "
             f"Contact gait = CPG gait in {s['contacts_match_cpg']['same']} of "
             f"{s['contacts_match_cpg']['cells']} stepping cells. Body falls: {s['falls']}."
             f"{_diverged(s)}", "",
             "![gaits](gaits.png)", ""]
    if len(by_seed) > 1:
        lines += ["Every seed (agreement by contacts up / down; by CPG phases up / down; contact gait = CPG gait):", ""]
        # "—" for a direction the compare did not sweep
        lines += [f"- seed {k}: {fmt_value(v['agreement_contacts']['up'])} / {fmt_value(v['agreement_contacts']['down'])}; "
                  f"{fmt_value(v['agreement_cpg']['up'])} / {fmt_value(v['agreement_cpg']['down'])}; "
                  f"{v['contacts_match_cpg']['same']} of {v['contacts_match_cpg']['cells']}; falls {v['falls']}"
                  + (f"; diverged {v['diverged']}" if v.get("diverged") else "")
                  for k, v in by_seed.items()]
        lines += [""]
    if all("measures" in v for v in by_seed.values()):
        lines += ["## Issue 13's measures (the body judged by its foot contacts)", ""]
        lines += _measures_table(by_seed)
        lines += ["", "Tables of the further seeds: `seed<N>/reduced/sweep.csv`, `seed<N>/embodied/sweep.csv`."
                  if len(by_seed) > 1 else "", ""]
    if s.get("fresh_starts"):
        lines += _fresh_lines(s["fresh_starts"])
    if s.get("springs_echo"):
        lines += _echo_table(s["springs_echo"])
    lines += ["## Transitions (ω up, ω down: the first ω_m of the new gait, 'other' and falls stepped over; the "
              "width lies between the middles of the steps where the gait changes, so equal sweeps give 0)", "",
             "| model | lower | upper | ω up | ω down | hysteresis width |", "|---|---|---|---|---|---|"]
    labels = {"reduced": "reduced", "embodied": "body (CPG phases)", "embodied_contacts": "body (foot contacts)"}
    for name in ("reduced", "embodied", "embodied_contacts"):
        for t in s["transitions"][name]:
            lines.append(f"| {labels[name]} | {display_name(t['lower'])} | {display_name(t['upper'])} | {fmt(t['up'])} | "
                         f"{fmt(t['down'])} | {fmt(t['width'])} |")
    ip = s.get("in_phase")
    if ip and ip["grows_below"]:
        lines += ["", f"The reduced model's {ip['gait']} (every leg in phase) is linearly stable above ω_m "
                  f"{ip['stable_above']:.3f} (Floquet multipliers; `gaitshift stability`); below it a "
                  f"{ip['grows_below']} grows, slowly near that edge, so a sweep whose points hold "
                  f"{ip['point_model_time']:g} model time units each leaves the {ip['gait']} lower."]
    pv = s["peak_v"]
    red_v, body_v = pv["reduced"], pv["embodied"]
    lines += ["", "## Speed", "",
              (f"Peak reduced v {red_v['v']:.3f} at ω_m {red_v['omega']:g} ({red_v['gait']}); " if red_v
               else "The reduced model has no finite speed; ")
              + (f"peak body speed {body_v['forward_speed_body_lengths_s']:.3f} body lengths/s at ω_m "
                 f"{body_v['omega']:g} ({body_v['gait']})." if body_v
                 else "the body has no speed: every point fell or diverged."), "", "![speed](speed.png)", "",
              "![phases](phases.png)", "", "![feet down in their phases' stance](stance.png)", "",
              "## Cost of transport (Hoyt & Taylor: a minimum inside each gait)", "",
              "| gait | points | speed at min (m/s) | min CoT | minimum inside the gait's range |", "|---|---|---|---|---|"]
    for c in s["cot_minima"]:
        inside = {True: "yes", False: "no (at an end)", None: "too few points"}[c["interior"]]
        lines.append(f"| {display_name(c['gait'])} | {c['points']} | {fmt(c['min_speed'])} | {fmt(c['min_cot'])} | {inside} |")
    if s.get("diagrams"):
        lines += ["", "## Gait diagrams (stance bars over two strides: reduced from its phases, body from its "
                  "foot contacts)", ""]
        lines += [f"![{p}]({p})" for p in s["diagrams"]]
    if s.get("recordings"):
        lines += ["", "## Recordings (body and reduced model on one timeline, each a fresh start at the middle of "
                  "one of the body's gait bands, named after the gait its own feet show; open with `rerun FILE`)", ""]
        lines += [f"- `{p}`" for p in s["recordings"]]
    lines += ["", "![cot](cot.png)", "", "Tables: `reduced/sweep.csv`, `embodied/sweep.csv`; numbers: `summary.json` "
              "(recomputable with `gaitshift.analysis.compare.summarize`).",
              "", "## Run", "", f"- config: `{json.dumps(dataclasses.asdict(cfg), sort_keys=True, default=str)}`",
              f"- versions: `{json.dumps(versions(), sort_keys=True)}`"]
    write_text(out / "report.md", "\n".join(lines) + "\n")
