"""Figures of the reproduction: force error against time (Figs. 6-8) and the speed sweep."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from cosim.atomic import atomic_path
from cosim.config import BAND

__all__ = ["force_error_figure", "save_atomic", "sweep_figure"]

COLOURS = {"preview": "tab:blue", "linear": "tab:orange"}


def save_atomic(fig: plt.Figure, path: Path, dpi: int = 110) -> Path:
    """Save a figure as PNG atomically (see :func:`cosim.atomic.atomic_path`)."""
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=dpi, metadata={"Software": None})
    finally:
        plt.close(fig)
    return path


def force_error_figure(tables: dict[str, pd.DataFrame], title: str, f_d: float) -> plt.Figure:
    """Contact force error against time while following, one trace per controller."""
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8.0, 5.6), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.4]})
    for name, df in tables.items():
        f = df[df["phase"] == "follow"]
        t = f["time_s"] - f["time_s"].iloc[0] if len(f) else f["time_s"]
        ax.plot(t, f["force_meas_normal_N"] - f_d, color=COLOURS.get(name), lw=0.6, alpha=0.35)
        ax.plot(t, f["force_true_N"] - f_d, color=COLOURS.get(name), lw=1.3, label=f"{name} (true force)")
        ax2.plot(t, f["tracking_error_m"] * 1e3, color=COLOURS.get(name), lw=1.0)
    for b in BAND:
        ax.axhline(b - f_d, color="grey", ls="--", lw=0.8)
    ax.set_ylabel("force error, N")
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8, title="thin: measured (noisy); dashed: band [9.5, 13.0] N",
              title_fontsize=7, framealpha=0.9)
    ax2.set_ylabel("path offset, mm")
    ax2.set_xlabel("time since the start of following, s")
    fig.tight_layout()
    return fig


def sweep_figure(summary: pd.DataFrame) -> plt.Figure:
    """Maximum tolerable speed per task: simulation beside the paper."""
    fig, ax = plt.subplots(figsize=(8.0, 4.0))
    contours = list(dict.fromkeys(summary["contour"]))
    width = 0.2
    for j, (ctrl, src) in enumerate([("preview", "sim"), ("linear", "sim"), ("preview", "paper"),
                                     ("linear", "paper")]):
        ys = []
        for c in contours:
            row = summary[(summary["contour"] == c) & (summary["controller"] == ctrl)].iloc[0]
            ys.append(row["max_speed_mm_s"] if src == "sim" else row["paper_max_speed_high_mm_s"])
        xs = [i + (j - 1.5) * width for i in range(len(contours))]
        label = f"{ctrl} ({'simulation' if src == 'sim' else 'paper'})"
        ax.bar(xs, ys, width, color=COLOURS[ctrl], alpha=1.0 if src == "sim" else 0.4,
               hatch=None if src == "sim" else "//", label=label)
    ax.set_xticks(range(len(contours)), contours)
    ax.set_ylabel("max tolerable speed, mm/s")
    ax.set_title("Tangential speed with the force inside [9.5, 13.0] N")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
