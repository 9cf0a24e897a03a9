"""Figures in the style of the source's Fig. 2-6 (matplotlib, PNG, written atomically).

matplotlib is used through its object API (``matplotlib.figure.Figure`` with the Agg canvas it
attaches by default), not pyplot: importing this module selects no backend and keeps no global
figure state, so it changes nothing for a program that also uses matplotlib interactively."""
from __future__ import annotations

import math
import os
from typing import Any, Callable, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..analysis.gait import display_name, wrap_phase
from .files import atomic_path

GAIT_COLORS = {
    "stand": "#9e9e9e", "walk": "#1f77b4", "trot": "#2ca02c", "pace": "#ff7f0e",
    "bound": "#d62728", "pronk": "#9467bd", "hop": "#9467bd", "other": "#222222", "diverged": "#ffbf00",
    "fell": "#8c564b",
}


PHASE_MARGIN = 0.15
"""Cycles repeated above 1 and below 0 in phase plots (grey bands)."""


def _subplots(*args: Any, figsize: tuple[float, float], **kw: Any) -> tuple[Figure, Any]:
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*args, **kw)


def _save(fig: Figure, path: str | os.PathLike) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")


def phases_figure(path: str | os.PathLike, t: np.ndarray, theta: np.ndarray, leg_names: Sequence[str],
                  title: str, strides: float = 3.0) -> None:
    """Fig. 2 style: sin(theta_i) over time (left) and the footfall diagram, stance = sin < 0 (right).

    Shows the last ``strides`` strides (all of the window when the legs stand).
    """
    span = float(t[-1] - t[0])
    advance = float(np.mean(theta[-1] - theta[0])) / (2.0 * np.pi)
    window = span if advance <= strides else span * strides / advance
    keep = t >= t[-1] - window
    t, theta = t[keep], theta[keep]
    fig, (a, b) = _subplots(1, 2, figsize=(11, 3.2), gridspec_kw={"width_ratios": [1.3, 1]})
    for j, name in enumerate(leg_names):
        a.plot(t, np.sin(theta[:, j]), label=name, lw=1.2)
        stance = np.sin(theta[:, j]) < 0
        edges = np.flatnonzero(np.diff(np.r_[0, stance.astype(int), 0]))
        for s, e in zip(edges[::2], edges[1::2]):
            b.broken_barh([(t[s], t[min(e, len(t) - 1)] - t[s])], (j - 0.4, 0.8), color="k")
    a.set_xlabel("time"); a.set_ylabel(r"$\sin\theta_i$"); a.legend(loc="upper right", ncol=len(leg_names), fontsize=8)
    b.set_yticks(range(len(leg_names)), leg_names); b.invert_yaxis(); b.set_xlabel("time")
    b.set_title("stance (sin θ < 0)", fontsize=9)
    fig.suptitle(title)
    _save(fig, path)


def gait_diagram_figure(path: str | os.PathLike, panels: Sequence[dict[str, Any]], title: str,
                        strides: float = 2.0) -> None:
    """Hildebrand gait diagrams side by side: stance bars per leg over the last ``strides`` strides.

    Each panel: ``title``, ``t`` (time), ``stance`` (time, legs) booleans, ``legs`` (names),
    ``period`` (the stride period; time is shown in strides, so a body in seconds and a reduced
    model in model time share one axis), ``duty`` and ``flight`` for the caption.
    """
    fig, axes = _subplots(1, len(panels), figsize=(5.2 * len(panels), 0.55 * max(len(p["legs"]) for p in panels) + 1.4),
                             squeeze=False)
    for ax, panel in zip(axes[0], panels):
        t, stance, period = np.asarray(panel["t"], float), np.asarray(panel["stance"], bool), float(panel["period"])
        if not (period > 0 and math.isfinite(period)) or t.size < 2:
            ax.set_title(f"{panel['title']}\n(no stride)", fontsize=9)
            ax.set_axis_off()
            continue
        keep = t >= t[-1] - strides * period
        tt = (t[keep] - t[keep][0]) / period
        for j, leg in enumerate(panel["legs"]):
            col = stance[keep, j]
            edges = np.flatnonzero(np.diff(np.r_[0, col.astype(int), 0]))
            ax.broken_barh([(tt[a], tt[min(b, tt.size - 1)] - tt[a]) for a, b in zip(edges[::2], edges[1::2])],
                           (j - 0.38, 0.76), color=GAIT_COLORS.get(panel.get("gait", ""), "k"))
        ax.set_yticks(range(len(panel["legs"])), panel["legs"]); ax.invert_yaxis()
        ax.set_xlim(0, strides); ax.set_xlabel("strides"); ax.grid(axis="x", color="0.85")
        cap = panel["title"]
        if panel.get("gait"):
            cap += f": {display_name(panel['gait'])}"
        extra = []
        if panel.get("duty") is not None:
            extra.append("duty " + " ".join(f"{d:.2f}" for d in panel["duty"]))
        if panel.get("flight") is not None:
            extra.append(f"flight {panel['flight']:.2f}")
        ax.set_title(cap + ("\n" + ", ".join(extra) if extra else ""), fontsize=9)
    fig.suptitle(title, y=1.14)
    _save(fig, path)


def _gait_scatter(ax: Axes, x: np.ndarray, y: np.ndarray, gaits: Sequence[str], **kw: Any) -> None:
    for g in dict.fromkeys(gaits):
        sel = np.array([gg == g for gg in gaits])
        ax.scatter(x[sel], y[sel], c=GAIT_COLORS.get(g, "k"), label=display_name(g), **kw)


def _up_down_by_gait(ax: Axes, rows: Sequence[dict[str, Any]], param: str,
                     value: Callable[[dict[str, Any]], float | None], gait_key: str, **legend: Any) -> None:
    """value(row) against the swept parameter, up (red line) and down (green), points by the row's
    gait_key; rows whose value is None are left out; one legend entry per label."""
    for direction, color, marker in (("up", "tab:red", "o"), ("down", "tab:green", "s")):
        rs = sorted((r for r in rows if r["direction"] == direction), key=lambda r: float(r[param]))
        pts = [(float(r[param]), y, r[gait_key]) for r in rs if (y := value(r)) is not None]
        if not pts:
            continue
        x, y = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
        ax.plot(x, y, color=color, lw=1, label=f"{param} {'increasing' if direction == 'up' else 'decreasing'}")
        _gait_scatter(ax, x, y, [p[2] for p in pts], s=14 if direction == "up" else 22, marker=marker,
                      zorder=3, edgecolors="none" if direction == "up" else "k", linewidths=0.4)
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), ncol=2, **legend)


def speed_figure(path: str | os.PathLike, rows: Sequence[dict[str, Any]], param: str, title: str,
                 ylabel: str = "mean speed v") -> None:
    """Fig. 4 style: v against the swept parameter, up (red line) and down (green), points by gait."""
    fig, ax = _subplots(figsize=(7, 4))
    # a body point that fell or diverged at once has no speed: left out (the helper skips None)
    _up_down_by_gait(ax, rows, param, lambda r: None if r.get("v") in (None, "") else float(r["v"]), "gait",
                     fontsize=8)
    ax.set_xlabel(param); ax.set_ylabel(ylabel); ax.set_title(title)
    _save(fig, path)


def gait_map_figure(path: str | os.PathLike, rows: Sequence[dict[str, Any]], x_param: str, y_param: str,
                    title: str) -> None:
    """Fig. 3 style: the gait at each (x, y) grid point, sweeping x up (left) and down (right)."""
    fig, axes = _subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, direction in zip(axes, ("up", "down")):
        rs = [r for r in rows if r["direction"] == direction]
        x = np.array([float(r[x_param]) for r in rs])
        y = np.array([float(r[y_param]) for r in rs])
        _gait_scatter(ax, x, y, [r["gait"] for r in rs], marker="s", s=22)
        ax.set_xlabel(x_param); ax.set_title(f"{x_param} {'increasing' if direction == 'up' else 'decreasing'}")
    axes[0].set_ylabel(y_param)
    handles, labels = [], []
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels:
                handles.append(h); labels.append(l)
    fig.legend(handles, labels, loc="center right", fontsize=8)
    fig.suptitle(title)
    fig.subplots_adjust(right=0.86)
    _save(fig, path)


def kik_figure(path: str | os.PathLike, rows: Sequence[dict[str, Any]], param: str = "k") -> None:
    """Fig. 6 style: KIK mean speed v (left) and hip-sway amplitude X_amp (right) against k."""
    fig, (a, b) = _subplots(1, 2, figsize=(10, 3.6))
    for direction, color in (("up", "tab:red"), ("down", "tab:green")):
        rs = sorted((r for r in rows if r["direction"] == direction), key=lambda r: float(r[param]))
        if not rs:
            continue
        x = np.array([float(r[param]) for r in rs])
        a.plot(x, [float(r["v"]) for r in rs], "o-", ms=3, color=color, label=direction)
        b.plot(x, [float(r["X_amp"]) for r in rs], "o-", ms=3, color=color, label=direction)
    xlabel = "k = k_x = k_y" if param == "k" else param  # only k moves both springs
    a.set_xlabel(xlabel); a.set_ylabel("v"); a.legend()
    b.set_xlabel(xlabel); b.set_ylabel("X_amp")
    fig.suptitle("KIK model")
    _save(fig, path)


def k2_map_figure(path: str | os.PathLike, peaks: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]],
                  claimed: float, tolerance: float) -> None:
    """K2 over the family of KIK phase definitions: v(k) as colour over (offset, k), one panel per
    phase source, blank where no gait is sustained; the peak of each column marked, the source's
    claimed peak as a band."""
    sources = list(dict.fromkeys(r["phase_source"] for r in rows))
    fig, axes = _subplots(1, len(sources), figsize=(6.2 * len(sources), 4.2), squeeze=False)
    vmax = max((float(r["v"]) for r in rows if r["sustained"]), default=1.0)
    for ax, src in zip(axes[0], sources):
        rs = [r for r in rows if r["phase_source"] == src]
        offs = sorted({float(r["offset_deg"]) for r in rs})
        ks = sorted({float(r["k"]) for r in rs})
        grid = np.full((len(ks), len(offs)), np.nan)
        for r in rs:
            if r["sustained"]:
                grid[ks.index(float(r["k"])), offs.index(float(r["offset_deg"]))] = float(r["v"])
        d_off = offs[1] - offs[0] if len(offs) > 1 else 1.0
        d_k = ks[1] - ks[0] if len(ks) > 1 else 1.0
        mesh = ax.pcolormesh(np.r_[offs, offs[-1] + d_off] - d_off / 2, np.r_[ks, ks[-1] + d_k] - d_k / 2, grid,
                             cmap="viridis", vmin=0.0, vmax=vmax, shading="flat")
        pk = [q for q in peaks if q["phase_source"] == src and q["peak_k"] is not None]
        ax.scatter([q["offset_deg"] for q in pk], [q["peak_k"] for q in pk], marker="*", s=70, color="tab:red",
                   label="peak of v(k)", zorder=3)
        ax.axhspan(claimed - tolerance, claimed + tolerance, color="tab:red", alpha=0.12, label=f"source: k ≈ {claimed:g}")
        ax.set_xlabel("phase offset δ (deg), θ₁ = φ + δ"); ax.set_ylabel("k = k_x = k_y")
        ax.set_title(f"θ from {'the hip sway' if src == 'hip' else 'each leg'} (blank: no sustained gait)", fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
        fig.colorbar(mesh, ax=ax, label="v")
    fig.suptitle("KIK: where v(k) peaks, for every phase definition")
    _save(fig, path)


def eigenvalue_figure(path: str | os.PathLike, omegas: np.ndarray, numeric: np.ndarray, source: np.ndarray,
                      threshold: float, claimed: float) -> None:
    """Largest real part of the standstill's eigenvalues, numerical vs the source's Eq. (6)."""
    fig, ax = _subplots(figsize=(6.5, 3.8))
    ax.plot(omegas, numeric, label="numerical Jacobian", color="k")
    ax.plot(omegas, source, "--", label="source Eq. (6)", color="tab:orange")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.axvline(threshold, color="k", ls=":", label=f"threshold (numerical) {threshold:.4f}")
    ax.axvline(claimed, color="tab:orange", ls=":", label=f"source's claim {claimed:g}")
    ax.set_xlabel("ω"); ax.set_ylabel("max Re λ"); ax.legend(fontsize=8); ax.set_title("Biped standstill")
    _save(fig, path)


def gait_bands_figure(path: str | os.PathLike, tables: dict[str, Sequence[dict[str, Any]]], param: str,
                      title: str) -> None:
    """One coloured strip per (model, direction): the gait at each swept value, side by side."""
    strips = [(f"{name} {d}", [r for r in rows if r["direction"] == d])
              for name, rows in tables.items() for d in ("up", "down")]
    fig, ax = _subplots(figsize=(10, 0.55 * len(strips) + 1.4))
    seen: dict[str, Any] = {}
    for i, (label, rs) in enumerate(strips):
        xs = sorted(float(r[param]) for r in rs)
        step = min(np.diff(xs)) if len(xs) > 1 else 1.0
        for r in rs:
            g = r["gait"]
            h = ax.barh(i, step, left=float(r[param]) - step / 2, color=GAIT_COLORS.get(g, "#ffbf00"),
                        edgecolor="white", linewidth=0.3)
            seen.setdefault(display_name(g), h)
    ax.set_yticks(range(len(strips)), [s[0] for s in strips]); ax.invert_yaxis()
    ax.set_xlabel(f"{param} (reduced units; body at sigma × {param} rad/s)")
    ax.legend(seen.values(), seen.keys(), fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.set_title(title)
    _save(fig, path)


def compare_speed_figure(path: str | os.PathLike, reduced: Sequence[dict[str, Any]], body: Sequence[dict[str, Any]],
                         param: str, body_key: str, title: str) -> None:
    """v of both models against the shared axis: normalised by each one's peak (left), raw (right)."""
    from ..analysis.compare import peak_normalised
    fig, (a, b) = _subplots(1, 2, figsize=(12, 4))
    b2 = b.twinx()
    for rows, key, name, ls, axis in ((reduced, "v", "reduced", "-", b), (body, body_key, "embodied", "--", b2)):
        norm = peak_normalised(rows, key)
        for d, color in (("up", "tab:red"), ("down", "tab:green")):
            idx = sorted((i for i, r in enumerate(rows) if r["direction"] == d), key=lambda i: float(rows[i][param]))
            x = [float(rows[i][param]) for i in idx]
            a.plot(x, [norm[i] for i in idx], ls, color=color, lw=1.2, label=f"{name} {d}")
            axis.plot(x, [float(rows[i][key]) if rows[i].get(key) not in (None, "") else np.nan for i in idx], ls,
                      color=color, lw=1.2)
    a.set_xlabel(param); a.set_ylabel("v / peak v"); a.legend(fontsize=8)
    b.set_xlabel(param); b.set_ylabel("reduced v (model units), solid"); b2.set_ylabel(f"embodied {body_key}, dashed")
    fig.suptitle(title)
    _save(fig, path)


def contact_in_stance_figure(path: str | os.PathLike, body: Sequence[dict[str, Any]], param: str,
                             legs: Sequence[str], title: str) -> None:
    """The legs' mean contact in stance (metrics.contact_in_stance: of a foot's ground time, the share
    in its phase's stance) against the swept axis, up (red) and down (green), points by contact gait:
    1 = feet down only in stance, 0.5 (dashed) = unrelated, below = inverted."""
    def mean(r: dict[str, Any]) -> float | None:
        vals = [r.get(f"contact_in_stance_{leg}") for leg in legs]
        return None if any(v in (None, "", "None", "nan") for v in vals) else float(np.mean([float(v) for v in vals]))

    fig, ax = _subplots(figsize=(7, 3.6))
    _up_down_by_gait(ax, body, param, mean, "gait_contacts", fontsize=7, loc="lower right")
    ax.axhline(0.5, color="0.5", ls="--", lw=0.8)
    ax.set_ylim(0, 1); ax.set_xlabel(param); ax.set_ylabel("ground time in the phase's stance")
    ax.set_title(title)
    _save(fig, path)


def relative_phase_figure(path: str | os.PathLike, tables: dict[str, tuple[Sequence[dict[str, Any]], str]],
                          param: str, legs: Sequence[str], title: str) -> None:
    """Relative phase of each leg against the first, per model ({name: (rows, column prefix)})."""
    fig, axes = _subplots(1, len(legs) - 1, figsize=(4.2 * (len(legs) - 1), 3.6), squeeze=False)
    markers = {"up": "o", "down": "x"}
    for ax, leg in zip(axes[0], legs[1:]):
        for (name, (rows, prefix)), color in zip(tables.items(), ("tab:blue", "tab:orange")):
            for d in ("up", "down"):
                rs = [r for r in rows if r["direction"] == d and r.get(f"{prefix}{leg}") not in (None, "", "nan")]
                xs = np.array([float(r[param]) for r in rs])
                ys = np.array([wrap_phase(float(r[f"{prefix}{leg}"])) for r in rs])
                ax.scatter(xs, ys, s=12, marker=markers[d], color=color, label=f"{name} {d}")
                # phases are in [0, 1) as everywhere; the circle is unrolled with a margin that
                # repeats the points near 0 and 1, so an in-phase leg reads as one band
                for shift, near in ((1.0, ys < PHASE_MARGIN), (-1.0, ys > 1.0 - PHASE_MARGIN)):
                    ax.scatter(xs[near], ys[near] + shift, s=12, marker=markers[d], color=color, alpha=0.35)
        ax.axhspan(-PHASE_MARGIN, 0.0, color="0.9", zorder=0); ax.axhspan(1.0, 1.0 + PHASE_MARGIN, color="0.9", zorder=0)
        ax.set_ylim(-PHASE_MARGIN, 1.0 + PHASE_MARGIN); ax.set_yticks([0, 0.25, 0.5, 0.75, 1.0])
        ax.set_xlabel(param); ax.set_title(f"{leg} vs {legs[0]} (cycles)", fontsize=9)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title)
    _save(fig, path)


def cot_figure(path: str | os.PathLike, rows: Sequence[dict[str, Any]], speed_key: str, cot_key: str,
               title: str) -> None:
    """Cost of transport against speed, one colour per gait (Hoyt & Taylor's plot)."""
    fig, ax = _subplots(figsize=(6.5, 4))
    for g in sorted({r["gait"] for r in rows}):
        pts = sorted((float(r[speed_key]), float(r[cot_key])) for r in rows
                     if r["gait"] == g and r.get(cot_key) not in (None, "", "None") and r.get(speed_key) not in (None, ""))
        if pts:
            ax.plot(*zip(*pts), "o-", ms=4, color=GAIT_COLORS.get(g, "#ffbf00"), label=display_name(g))
    ax.set_xlabel(speed_key); ax.set_ylabel("cost of transport"); ax.set_title(title)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:  # every point fell or diverged: say so on the figure instead of an empty legend
        ax.text(0.5, 0.5, "no point with a cost of transport", ha="center", va="center", transform=ax.transAxes)
    _save(fig, path)
