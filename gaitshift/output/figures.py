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
