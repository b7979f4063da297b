"""Figures of the experiments, saved atomically as PNG.

The time-series figure mirrors the paper's figs. 8-13 in simulation: the
pendulum angle (fig. 8), the disk angle with the operator's target and the
command (figs. 9, 11), the control effort (fig. 10) and the perturbation w
with its estimates (figs. 12, 13).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from furuta_gym.metrics import EpisodeTrace
from furuta_gym.runinfo import atomic_write

__all__ = ["plot_trace", "save_figure"]


def save_figure(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG, atomically, and close it."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return atomic_write(path, buf.getvalue())


def plot_trace(
    traces: Mapping[str, EpisodeTrace],
    path: str | Path,
    title: str = "",
    estimates: Mapping[str, np.ndarray] | None = None,
) -> Path:
    """Time series of one or more episodes (one colour per label).

    ``estimates`` may map a label to an (T, 2) array of the disturbance
    observer's (ŵ1, ŵ3), drawn against the true w.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    ax2, ax1, axu, axw = axes
    first = next(iter(traces.values()))
    t = first.time
    c = first.command
    if np.any(c != 0):
        for ax in axes:
            ax.fill_between(
                t,
                0,
                1,
                where=c > 0,
                color="tab:orange",
                alpha=0.12,
                lw=0,
                transform=ax.get_xaxis_transform(),
            )
            ax.fill_between(
                t,
                0,
                1,
                where=c < 0,
                color="tab:blue",
                alpha=0.12,
                lw=0,
                transform=ax.get_xaxis_transform(),
            )
    for label, tr in traces.items():
        t = tr.time
        (line,) = ax2.plot(t, np.degrees(tr.state[:, 2]), label=label, lw=1)
        ax1.plot(t, np.degrees(tr.state[:, 0]), color=line.get_color(), lw=1.2)
        axu.plot(t, tr.torque, color=line.get_color(), lw=0.8)
        if estimates and label in estimates:
            est = np.asarray(estimates[label])
            axw.plot(
                t, 1e3 * est[:, 0], color=line.get_color(), lw=0.8, ls="--", label=f"ŵ1 {label}"
            )
            axw.plot(
                t, 1e3 * est[:, 1], color=line.get_color(), lw=0.8, ls=":", label=f"ŵ3 {label}"
            )
    if np.isfinite(first.target).any():
        ax1.step(
            first.time,
            np.degrees(first.target),
            where="post",
            color="k",
            lw=1,
            ls="--",
            label="target",
        )
        ax1.legend(loc="best", fontsize=8)
    axw.plot(first.time, 1e3 * first.w, color="k", lw=1.2, label="w (true)")
    ax2.set_ylabel("θ2 pendulum (°)")
    ax1.set_ylabel("θ1 disk (°)")
    axu.set_ylabel("T1 torque (N·m)")
    axw.set_ylabel("w (mrad)")
    axw.set_xlabel("time (s)   shading: right press orange, left press blue")
    ax2.legend(loc="best", fontsize=8)
    axw.legend(loc="best", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)
