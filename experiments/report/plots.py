"""Figures of the experiments, saved atomically as PNG (and episode GIFs).

* :func:`plot_trace`: time series mirroring the paper's figs. 8-13 in
  simulation: the pendulum angle (fig. 8), the disk angle with the
  operator's target and the command (figs. 9, 11), the control effort
  (fig. 10) and the perturbation w with its estimates (figs. 12, 13).
* :func:`plot_metric_bars`: per policy, the mean of a metric with its 95 %
  CI and the CVaR of the worst 10 % of episodes.
* :func:`plot_robustness`: a metric against the level of each robustness
  family, one line per policy.
* :func:`plot_roa`: the sampled region of attraction, one map per policy.
* :func:`plot_breaking_points`: where each policy breaks: the held rate of
  every level of every family, one row per policy.
* :func:`write_gif`: frames from render_mode "rgb_array" as a GIF (Pillow).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from furuta_gym.metrics import EpisodeTrace
from furuta_gym.runinfo import atomic_write

__all__ = [
    "plot_metric_bars",
    "plot_roa",
    "plot_robustness",
    "plot_trace",
    "save_figure",
    "write_gif",
    "write_mp4",
]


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
    w_max = max(float(np.max(np.abs(tr.w))) for tr in traces.values())
    if w_max > 0:  # estimates of a falling episode would swamp the scale
        axw.set_ylim(-2.5e3 * w_max, 2.5e3 * w_max)
    ax2.set_ylabel("θ2 pendulum (°)")
    ax1.set_ylabel("θ1 disk (°)")
    axu.set_ylabel("T1 torque (N·m)")
    axw.set_ylabel("w (mrad)")
    whose = f" of {next(iter(traces))}'s episode" if len(traces) > 1 else ""
    axw.set_xlabel(f"time (s)   shading: the command{whose}, right press orange, left blue")
    ax2.legend(loc="best", fontsize=8)
    axw.legend(loc="best", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def _policy_colors(policies: Sequence[str]) -> dict[str, Any]:
    """A fixed colour per policy, in order (matplotlib's tab10 cycle)."""
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {p: cmap(i % 10) for i, p in enumerate(policies)}


def _yerr(rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """Asymmetric error bars (2, n) from ci_low/ci_high around the mean (0 when undefined)."""
    low, high = [], []
    for r in rows:
        m, lo, hi = (_num(r.get(k)) for k in ("mean", "ci_low", "ci_high"))
        low.append(m - lo if np.isfinite(m - lo) else 0.0)
        high.append(hi - m if np.isfinite(hi - m) else 0.0)
    return np.maximum(np.array([low, high]), 0.0)


def _num(value: Any) -> float:
    return math.nan if value is None else float(value)


#: the outcomes a policy that always fell still shows (at 0 or 1) in the bars and curves
RATE_OUTCOMES = ("fell", "held", "navigated")


def _always_fell(cells: Mapping[tuple[str, str, str], Any], policy: str, scenarios: Any) -> bool:
    """Whether ``policy`` fell in every episode of every listed (evaluated) scenario."""
    found = [cells[(policy, s, "fell")] for s in scenarios if (policy, s, "fell") in cells]
    return bool(found) and all(_num(r["mean"]) == 1.0 for r in found)


def plot_metric_bars(
    rows: Sequence[Mapping[str, Any]],
    scenarios: Sequence[str],
    metrics: Sequence[str],
    path: str | Path,
    title: str = "",
) -> Path:
    """Bars of each policy's mean with its 95 % CI, and its CVaR 10 % (black ×).

    One panel per (metric, scenario): rows of panels are ``metrics``, columns
    ``scenarios``. ``rows`` are summary rows of
    :func:`experiments.protocol.aggregate.summarize_sets`.
    In the panels of metrics other than ``fell``, a policy that fell in every
    episode of that scenario is left out (its metrics describe the fall only
    and would flatten the others' bars); the ``fell`` panels show every policy.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from furuta_gym.metrics import METRICS

    if not scenarios or not metrics:
        raise ValueError("plot_metric_bars needs at least one scenario and one metric")
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    colors = _policy_colors(policies)
    cells = {(r["policy"], r["scenario"], r["metric"]): r for r in rows}
    fig, axes = plt.subplots(
        len(metrics),
        len(scenarios),
        figsize=(3.2 * len(scenarios) + 1, 2.3 * len(metrics) + 0.6),
        squeeze=False,
    )
    for i, metric in enumerate(metrics):
        for j, scenario in enumerate(scenarios):
            ax = axes[i, j]
            chosen = [
                cells[(p, scenario, metric)]
                for p in policies
                if (p, scenario, metric) in cells
                and (metric in RATE_OUTCOMES or not _always_fell(cells, p, [scenario]))
            ]
            x = np.arange(len(chosen))
            means = np.array([_num(r["mean"]) for r in chosen])
            ax.bar(
                x,
                np.nan_to_num(means),
                yerr=_yerr(chosen),
                color=[colors[r["policy"]] for r in chosen],
                capsize=3,
                error_kw={"lw": 0.8},
            )
            ax.plot(x, [_num(r["cvar10"]) for r in chosen], "kx", ms=5, label="CVaR 10 %")
            for k, m in enumerate(means):
                if not np.isfinite(m):
                    ax.text(k, 0, "n/a", ha="center", va="bottom", fontsize=7)
            ax.set_xticks(x, [r["policy"] for r in chosen], rotation=45, ha="right", fontsize=7)
            unit = METRICS[metric][0]
            if j == 0:
                ax.set_ylabel(f"{metric}" + (f" ({unit})" if unit else ""), fontsize=8)
            if i == 0:
                ax.set_title(scenario, fontsize=9)
            ax.tick_params(axis="y", labelsize=7)
            ax.grid(axis="y", alpha=0.3)
    axes[0, -1].legend(fontsize=7, loc="best")
    fig.suptitle(title or "mean with 95 % CI (bars), CVaR of the worst 10 % (×)")
    fig.tight_layout()
    return save_figure(fig, path)


def plot_robustness(
    rows: Sequence[Mapping[str, Any]],
    families: Sequence[Any],
    metric: str,
    path: str | Path,
    paired: str | None = None,
) -> Path:
    """Robustness curves: ``metric`` against each family's level, one line per policy.

    One panel per :class:`experiments.protocol.scenarios.Family` (levels that were not
    evaluated are skipped); the band is the 95 % CI of the mean. For metrics
    other than ``fell`` and ``held``, a policy that fell in every episode at
    every level of a family is left out of that panel (as in
    :func:`plot_metric_bars`). With ``paired="hinf"`` (or ``"lqr"``), the
    curves are the paired differences policy − that baseline per level, with
    their run-level bootstrap 95 % CI (the rows' ``paired`` entries).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from furuta_gym.metrics import METRICS

    policies = list(dict.fromkeys(r["policy"] for r in rows))
    colors = _policy_colors(policies)
    cells = {(r["policy"], r["scenario"], r["metric"]): r for r in rows}
    shown = [
        f for f in families if sum((policies[0], s.name, metric) in cells for s in f.levels) >= 2
    ]
    if not shown:
        raise ValueError(f"no family has two evaluated levels for {metric!r}")
    cols = min(4, len(shown))
    nrows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.4 * cols, 2.7 * nrows + 0.5), squeeze=False)
    unit = METRICS[metric][0]
    for ax, family in zip(axes.flat, shown, strict=False):
        for p in policies:
            if metric not in RATE_OUTCOMES and _always_fell(
                cells, p, [s.name for s in family.levels]
            ):
                continue
            pts = [
                (s.level, cells[(p, s.name, metric)])
                for s in family.levels
                if (p, s.name, metric) in cells
            ]
            if not pts:
                continue
            if paired is not None:
                if p == paired:
                    continue
                diffs = [(lv, (r.get("paired") or {}).get(paired)) for lv, r in pts]
                pts = [
                    (lv, {"mean": c["diff"], "ci_low": c["diff_low"], "ci_high": c["diff_high"]})
                    for lv, c in diffs
                    if c is not None
                ]
                if not pts:
                    continue
            x = np.array([lv for lv, _ in pts], dtype=float)
            m = np.array([_num(r["mean"]) for _, r in pts])
            lo = np.array([_num(r["ci_low"]) for _, r in pts])
            hi = np.array([_num(r["ci_high"]) for _, r in pts])
            ax.plot(x, m, "o-", color=colors[p], lw=1.2, ms=3, label=p)
            ax.fill_between(x, lo, hi, color=colors[p], alpha=0.15, lw=0)
        ax.set_title(family.name, fontsize=9)
        ax.set_xlabel(f"level ({family.unit})", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(shown) :]:
        ax.axis("off")
    what = metric if paired is None else f"{metric} − {paired}'s"
    axes[0, 0].set_ylabel(what + (f" ({unit})" if unit else ""), fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if paired is None:
        fig.suptitle(f"robustness: {metric} against the perturbation level (mean, 95 % CI)")
    else:
        fig.suptitle(
            f"robustness, paired: {metric} of each policy minus {paired}'s on the same episodes "
            "(mean difference, run-level bootstrap 95 % CI)"
        )
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    if labels:  # (no line at all: e.g. every policy but the paired baseline always fell)
        fig.legend(
            handles, labels, loc="lower center", fontsize=8, ncol=min(len(labels), 8), frameon=False
        )
    return save_figure(fig, path)


def plot_breaking_points(
    scores: Mapping[str, Mapping[str, Any]], families: Sequence[Any], path: str | Path
) -> Path:
    """Where each policy breaks: per family, the success rate of each level, one row per policy.

    ``scores`` is :func:`experiments.protocol.robustness.robustness_scores`: the success
    is navigated on FurutaNav-v0 levels, held on holding-only ones (protocol
    v3). Green: every episode a success, red: none; a black frame marks the
    levels that pass (at least 90 % of episodes), ▼ the nominal level. The
    title of each panel gives the family; each row's label its score.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.protocol.robustness import LEVEL_PASSED

    policies = list(scores)
    shown = [f for f in families if any(f.name in scores[p]["families"] for p in policies)]
    if not shown:
        raise ValueError("no family was evaluated")
    cols = min(3, len(shown))
    nrows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(
        nrows, cols, figsize=(4.6 * cols, (0.32 * len(policies) + 1.1) * nrows + 0.6), squeeze=False
    )
    for ax, family in zip(axes.flat, shown, strict=False):
        levels = next(
            scores[p]["families"][family.name]["levels"]
            for p in policies
            if family.name in scores[p]["families"]
        )
        grid = np.full((len(policies), len(levels)), np.nan)
        labels = []
        for i, p in enumerate(policies):
            entry = scores[p]["families"].get(family.name)
            if entry is None:
                labels.append(p)
                continue
            grid[i, : len(entry["success_rate"])] = entry["success_rate"]
            labels.append(f"{p} ({entry['score']:.2f})")
            for j, rate in enumerate(entry["success_rate"]):
                if np.isfinite(rate) and rate >= LEVEL_PASSED:
                    ax.add_patch(
                        plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, lw=0.6, ec="k")
                    )
        ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto", interpolation="nearest")
        ax.set_yticks(range(len(policies)), labels, fontsize=7)
        step = max(1, len(levels) // 6)
        ticks = list(range(0, len(levels), step))
        ax.set_xticks(ticks, [f"{levels[t]:g}" for t in ticks], fontsize=7)
        ax.set_xlabel(f"level ({family.unit})", fontsize=8)
        nominal = next(
            (
                scores[p]["families"][family.name]["nominal"]
                for p in policies
                if family.name in scores[p]["families"]
            ),
            None,
        )
        if nominal is not None and nominal in levels:
            ax.plot(levels.index(nominal), -0.9, "kv", ms=4, clip_on=False)
        ax.set_title(family.name, fontsize=9)
    for ax in list(axes.flat)[len(shown) :]:
        ax.axis("off")
    fig.suptitle(
        "where each policy breaks: success rate per level (navigated on FurutaNav-v0, else "
        "held; green 1, red 0; framed: passed, ≥ 90 % of episodes; ▼ nominal; (score): "
        "fraction of levels passed)",
        fontsize=9,
    )
    fig.tight_layout()
    return save_figure(fig, path)


def write_gif(frames: Sequence[np.ndarray], path: str | Path, fps: float = 10.0) -> Path:
    """Write RGB frames (H, W, 3) uint8 as a looping GIF, atomically (with Pillow).

    Consecutive identical frames are merged by Pillow (their durations add up).
    Raises ValueError on no frames or frames of another shape.
    """
    from PIL import Image

    from furuta_gym.runinfo import atomic_open

    if len(frames) == 0:
        raise ValueError("write_gif needs at least one frame")
    if not (fps > 0 and math.isfinite(fps)):
        raise ValueError(f"fps must be positive, got {fps!r}")
    shape = np.asarray(frames[0]).shape
    arrays = []
    for f in frames:
        a = np.asarray(f)
        if a.shape != shape or a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
            raise ValueError(f"frames must all be (H, W, 3) uint8 like the first {shape}")
        arrays.append(a)
    # One palette for every frame (so unchanged pixels stay unchanged and compress), made
    # from up to 16 frames spread over the episode so that colours appearing late are in it.
    sample = np.concatenate(
        [arrays[i] for i in np.linspace(0, len(arrays) - 1, min(16, len(arrays))).astype(int)]
    )
    palette = Image.fromarray(sample).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    images = [
        Image.fromarray(a).quantize(palette=palette, dither=Image.Dither.NONE) for a in arrays
    ]
    with atomic_open(path, "wb") as out:
        images[0].save(
            out,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=round(1000 / fps),
            loop=0,
            optimize=False,
        )
    return Path(path)


def write_mp4(frames: Sequence[np.ndarray], path: str | Path, fps: float = 10.0) -> Path:
    """Write RGB frames (H, W, 3) uint8 as an H.264 MP4 at ``fps``, atomically.

    Encoded by the ffmpeg that the ``imageio-ffmpeg`` package ships (yuv420p, which
    every browser and player reads; an odd width or height loses its last pixel row
    or column). Raises ValueError on no frames or frames of another shape.
    """
    import tempfile

    import imageio_ffmpeg

    from furuta_gym.runinfo import atomic_write

    if len(frames) == 0:
        raise ValueError("write_mp4 needs at least one frame")
    if not (fps > 0 and math.isfinite(fps)):
        raise ValueError(f"fps must be positive, got {fps!r}")
    shape = np.asarray(frames[0]).shape
    if len(shape) != 3 or shape[2] != 3 or shape[0] < 2 or shape[1] < 2:
        raise ValueError(f"frames must be (H, W, 3) uint8, got {shape}")
    height, width = shape[0] - shape[0] % 2, shape[1] - shape[1] % 2
    with tempfile.TemporaryDirectory() as tmp:
        # ffmpeg writes a file by name: encode beside, then put it in place atomically.
        encoded = Path(tmp) / "video.mp4"
        writer = imageio_ffmpeg.write_frames(
            str(encoded),
            (width, height),
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=1,
            ffmpeg_log_level="error",
            output_params=["-movflags", "+faststart"],
        )
        writer.send(None)  # start ffmpeg
        try:
            for frame in frames:
                a = np.asarray(frame)
                if a.shape != shape or a.dtype != np.uint8:
                    raise ValueError(f"frames must all be (H, W, 3) uint8 like the first {shape}")
                writer.send(np.ascontiguousarray(a[:height, :width]))
        finally:
            writer.close()
        atomic_write(path, encoded.read_bytes())
    return Path(path)


def plot_roa(maps: Mapping[str, Any], path: str | Path, title: str = "") -> Path:
    """One map per policy of the sampled region of attraction (:mod:`experiments.certify.roa`).

    ``maps`` maps a label to an :class:`experiments.certify.roa.ROAResult`; each initial (θ2, θ̇2)
    is drawn settled (green), oscillating (orange) or fell (red).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    names = list(maps)
    cols = min(3, max(1, len(names)))
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    colours = ["tab:green", "tab:orange", "tab:red"]
    codes = {"settled": 0, "oscillating": 1, "fell": 2}
    for ax, name in zip(axes.ravel(), names, strict=False):
        roa = maps[name]
        grid = np.vectorize(codes.__getitem__)(roa.labels)
        th, om = roa.theta2_deg, roa.dtheta2_deg_s
        dx, dy = (th[1] - th[0]) / 2, (om[1] - om[0]) / 2
        ax.imshow(
            grid,
            origin="lower",
            aspect="auto",
            cmap=ListedColormap(colours),
            vmin=0,
            vmax=2,
            extent=(th[0] - dx, th[-1] + dx, om[0] - dy, om[-1] + dy),
            interpolation="nearest",
        )
        ax.set_title(f"{name}: {100 * roa.fraction:.0f} % settled", fontsize=10)
        ax.set_xlabel("initial θ2 (deg)")
        ax.set_ylabel("initial θ̇2 (deg/s)")
    for ax in axes.ravel()[len(names) :]:
        ax.axis("off")
    fig.legend(
        handles=[Patch(color=c, label=k) for k, c in zip(codes, colours, strict=True)],
        loc="lower center",
        ncol=3,
    )
    fig.suptitle(title or "region of attraction, sampled (5 s from each initial state)")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return save_figure(fig, path)
