"""Figures in the style of the source's Fig. 2-6 (matplotlib, PNG, written atomically)."""
from __future__ import annotations

import os
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..analysis.gait import display_name  # noqa: E402
from .files import atomic_path  # noqa: E402

GAIT_COLORS = {
    "stand": "#9e9e9e", "walk": "#1f77b4", "trot": "#2ca02c", "pace": "#ff7f0e",
    "bound": "#d62728", "pronk": "#9467bd", "hop": "#9467bd", "other": "#222222", "diverged": "#ffbf00",
}


def _save(fig: plt.Figure, path: str | os.PathLike) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)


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
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.2), gridspec_kw={"width_ratios": [1.3, 1]})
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


def _gait_scatter(ax: plt.Axes, x: np.ndarray, y: np.ndarray, gaits: Sequence[str], **kw: Any) -> None:
    for g in dict.fromkeys(gaits):
        sel = np.array([gg == g for gg in gaits])
        ax.scatter(x[sel], y[sel], c=GAIT_COLORS.get(g, "k"), label=display_name(g), **kw)


def speed_figure(path: str | os.PathLike, rows: Sequence[dict[str, Any]], param: str, title: str,
                 ylabel: str = "mean speed v") -> None:
    """Fig. 4 style: v against the swept parameter, up (red line) and down (green), points by gait."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for direction, color, marker in (("up", "tab:red", "o"), ("down", "tab:green", "s")):
        rs = sorted((r for r in rows if r["direction"] == direction), key=lambda r: float(r[param]))
        if not rs:
            continue
        x = np.array([float(r[param]) for r in rs])
        v = np.array([float(r["v"]) for r in rs])
        ax.plot(x, v, color=color, lw=1, label=f"{param} {'increasing' if direction == 'up' else 'decreasing'}")
        _gait_scatter(ax, x, v, [r["gait"] for r in rs], s=14 if direction == "up" else 22, marker=marker,
                      zorder=3, edgecolors="none" if direction == "up" else "k", linewidths=0.4)
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), fontsize=8, ncol=2)
    ax.set_xlabel(param); ax.set_ylabel(ylabel); ax.set_title(title)
    _save(fig, path)


def gait_map_figure(path: str | os.PathLike, rows: Sequence[dict[str, Any]], x_param: str, y_param: str,
                    title: str) -> None:
    """Fig. 3 style: the gait at each (x, y) grid point, sweeping x up (left) and down (right)."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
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
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    for direction, color in (("up", "tab:red"), ("down", "tab:green")):
        rs = sorted((r for r in rows if r["direction"] == direction), key=lambda r: float(r[param]))
        if not rs:
            continue
        x = np.array([float(r[param]) for r in rs])
        a.plot(x, [float(r["v"]) for r in rs], "o-", ms=3, color=color, label=direction)
        b.plot(x, [float(r["X_amp"]) for r in rs], "o-", ms=3, color=color, label=direction)
    a.set_xlabel("k = k_x = k_y"); a.set_ylabel("v"); a.legend()
    b.set_xlabel("k = k_x = k_y"); b.set_ylabel("X_amp")
    fig.suptitle("KIK model")
    _save(fig, path)


def eigenvalue_figure(path: str | os.PathLike, omegas: np.ndarray, numeric: np.ndarray, source: np.ndarray,
                      threshold: float, claimed: float) -> None:
    """Largest real part of the standstill's eigenvalues, numerical vs the source's Eq. (6)."""
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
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
    fig, ax = plt.subplots(figsize=(10, 0.55 * len(strips) + 1.4))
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
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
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


def relative_phase_figure(path: str | os.PathLike, tables: dict[str, tuple[Sequence[dict[str, Any]], str]],
                          param: str, legs: Sequence[str], title: str) -> None:
    """Relative phase of each leg against the first, per model ({name: (rows, column prefix)})."""
    fig, axes = plt.subplots(1, len(legs) - 1, figsize=(4.2 * (len(legs) - 1), 3.6), squeeze=False)
    markers = {"up": "o", "down": "x"}
    for ax, leg in zip(axes[0], legs[1:]):
        for (name, (rows, prefix)), color in zip(tables.items(), ("tab:blue", "tab:orange")):
            for d in ("up", "down"):
                rs = [r for r in rows if r["direction"] == d and r.get(f"{prefix}{leg}") not in (None, "", "nan")]
                # wrapped to [-0.25, 0.75): in-phase legs sit at 0 rather than at both 0 and 1
                ys = [(float(r[f"{prefix}{leg}"]) + 0.25) % 1.0 - 0.25 for r in rs]
                ax.scatter([float(r[param]) for r in rs], ys, s=12, marker=markers[d], color=color,
                           label=f"{name} {d}")
        ax.set_ylim(-0.3, 0.8); ax.set_yticks([-0.25, 0, 0.25, 0.5, 0.75])
        ax.set_xlabel(param); ax.set_title(f"{leg} vs {legs[0]} (cycles)", fontsize=9)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title)
    _save(fig, path)


def cot_figure(path: str | os.PathLike, rows: Sequence[dict[str, Any]], speed_key: str, cot_key: str,
               title: str) -> None:
    """Cost of transport against speed, one colour per gait (Hoyt & Taylor's plot)."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for g in sorted({r["gait"] for r in rows}):
        pts = sorted((float(r[speed_key]), float(r[cot_key])) for r in rows
                     if r["gait"] == g and r.get(cot_key) not in (None, "", "None") and r.get(speed_key) not in (None, ""))
        if pts:
            ax.plot(*zip(*pts), "o-", ms=4, color=GAIT_COLORS.get(g, "#ffbf00"), label=display_name(g))
    ax.set_xlabel(speed_key); ax.set_ylabel("cost of transport"); ax.set_title(title); ax.legend(fontsize=8)
    _save(fig, path)
