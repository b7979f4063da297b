"""Per-seed learning curves and the seed spread of each recipe (issue 24, item 5).

    python -m experiments.studies.seed_curves LABEL=RUN[,RUN...] [LABEL=...] --out FIG.png \
        [--metric M ...] [--md FILE] [--bundle DIR]

Every ``LABEL=RUN,...`` is one recipe and its training seeds. A ``RUN`` is a run directory
(``furuta train --out``: its ``evaluations.json`` and ``metadata.json``), a *curve file*
(the small JSON ``--bundle`` writes) or a directory of curve files. The figure has one panel
per metric (rows) and recipe (columns), one line per seed (labelled by its training seed) on
the periodic evaluations ``furuta train`` records (``--eval-freq``, ``--eval-episodes``:
randomized episodes of the training env, never the protocol's evaluation seeds), so a seed
that drifts away from its siblings shows. The table (printed, and with ``--md`` written
atomically) is the seed spread at the last evaluation: per metric the seeds' minimum,
median and maximum.

``--bundle DIR`` writes every run's curve to ``DIR/LABEL/seedK.json`` (a few kB: the
evaluations, the seed, the steps and wall time of the run, the recipe's command line), so
a figure made from runs that are not committed can be made again from the repository::

    python -m experiments.studies.seed_curves \
        "lqg-track residual=docs/site/curves/ppo-residual-lqg-track" --out FIG.png

Exit codes: 0 done, 2 a usage error (an unreadable run, an unknown metric).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["CURVE_METRICS", "Curve", "load_curves", "main", "plot_seed_curves", "spread_table"]

#: the metrics drawn by default (rows of the figure)
CURVE_METRICS = ("rms_tracking", "navigated", "return")
#: curve-file format version
CURVE_FORMAT = 1


class Curve(dict):
    """One seed's periodic evaluations: ``{"seed", "timesteps_done", "wall_time_s",
    "command", "commit", "evaluations": [{"timesteps": ..., metric: value, ...}, ...]}``
    (the run's portable command line and commit, never its directory)."""


def _from_run(run: Path) -> Curve:
    """The curve of a run directory (its evaluations.json and metadata.json)."""
    evals = json.loads((run / "evaluations.json").read_text(encoding="utf-8"))
    meta = json.loads((run / "metadata.json").read_text(encoding="utf-8"))
    return Curve(
        format=CURVE_FORMAT,
        seed=meta.get("seed"),
        timesteps_done=meta.get("timesteps_done"),
        wall_time_s=meta.get("wall_time_s"),
        command=meta.get("command"),
        commit=(meta.get("provenance") or {}).get("git_commit"),
        evaluations=evals,
    )


def _from_file(path: Path) -> Curve:
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or not isinstance(data.get("evaluations"), list):
        raise ValueError(f"{path} is not a curve file (no 'evaluations' list)")
    return Curve(data)


def load_curves(spec: str) -> list[Curve]:
    """The curves of ``RUN[,RUN...]`` (run directories, curve files, directories of them).

    Raises
    ------
    ValueError
        When a path is neither, or its files cannot be read.
    """
    curves: list[Curve] = []
    for item in (s for s in spec.split(",") if s):
        path = Path(item)
        try:
            if (path / "evaluations.json").is_file():
                curves.append(_from_run(path))
            elif path.is_file():
                curves.append(_from_file(path))
            elif path.is_dir() and sorted(path.glob("*.json")):
                curves.extend(_from_file(p) for p in sorted(path.glob("*.json")))
            else:
                raise ValueError(
                    f"{item}: not a run directory (no evaluations.json), curve file or "
                    "directory of curve files"
                )
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{item}: cannot read it ({exc})") from None
    curves.sort(key=lambda c: (c.get("seed") is None, c.get("seed") or 0))
    return curves


def _values(curve: Curve, metric: str) -> tuple[np.ndarray, np.ndarray]:
    evals = curve["evaluations"]
    steps = np.array([float(e["timesteps"]) for e in evals])
    vals = np.array([np.nan if e.get(metric) is None else float(e[metric]) for e in evals])
    return steps, vals


def spread_table(recipes: Mapping[str, Sequence[Curve]], metrics: Sequence[str]) -> str:
    """The seeds' minimum / median / maximum of each metric at their last evaluation (Markdown)."""
    from furuta_gym.metrics import METRICS

    head = ["recipe", "seeds", "steps"]
    for m in metrics:
        unit = METRICS.get(m, ("", ""))[0]
        head.append(f"{m}{f' ({unit})' if unit else ''}: min / median / max")
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for label, curves in recipes.items():
        last = [c["evaluations"][-1] for c in curves if c["evaluations"]]
        steps = sorted({int(e["timesteps"]) for e in last})
        row = [label, str(len(last)), "/".join(f"{s:,}" for s in steps)]
        for m in metrics:
            v = np.array([np.nan if e.get(m) is None else float(e[m]) for e in last])
            v = v[np.isfinite(v)]
            row.append(
                "–" if v.size == 0 else f"{np.min(v):.3g} / {np.median(v):.3g} / {np.max(v):.3g}"
            )
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def plot_seed_curves(
    recipes: Mapping[str, Sequence[Curve]], path: str | Path, metrics: Sequence[str]
) -> Path:
    """Panels (metric × recipe), one line per seed against environment steps; saved atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.report.plots import save_figure
    from furuta_gym.metrics import METRICS

    rows, cols = len(metrics), len(recipes)
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.6 * cols + 0.6, 2.5 * rows + 0.6), sharex="col", squeeze=False
    )
    for j, (label, curves) in enumerate(recipes.items()):
        for i, metric in enumerate(metrics):
            ax = axes[i][j]
            for curve in curves:
                steps, vals = _values(curve, metric)
                ax.plot(steps, vals, marker="o", ms=2.5, lw=1, label=f"seed {curve.get('seed')}")
            if i == 0:
                ax.set_title(f"{label} ({len(curves)} seeds)", fontsize=9)
            if j == 0:
                unit = METRICS.get(metric, ("", ""))[0]
                ax.set_ylabel(f"{metric} ({unit})" if unit else metric, fontsize=8)
            if i == rows - 1:
                ax.set_xlabel("environment steps", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        axes[0][j].legend(fontsize=6, ncol=2)
    fig.suptitle("training evaluations per seed (randomized episodes of the training env)")
    return save_figure(fig, path)


def _bundle(recipes: Mapping[str, Sequence[Curve]], root: Path) -> list[Path]:
    from furuta_gym.runinfo import atomic_write_json

    out = []
    for label, curves in recipes.items():
        name = re.sub(r"[^A-Za-z0-9._-]+", "-", label).strip("-") or "recipe"
        for k, curve in enumerate(curves):
            seed = curve.get("seed")
            stem = f"seed{seed}" if seed is not None else f"run{k}"
            out.append(atomic_write_json(root / name / f"{stem}.json", dict(curve)))
    return out


def main(argv: list[str] | None = None) -> int:
    """Draw the recipes' per-seed curves (``LABEL=RUN,...``) and print their seed spread."""
    parser = argparse.ArgumentParser(
        prog="python -m experiments.studies.seed_curves", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "recipes", nargs="+", metavar="LABEL=RUN[,RUN...]", help="a recipe and its seeds' runs"
    )
    parser.add_argument("--out", required=True, type=Path, help="the figure (PNG)")
    parser.add_argument(
        "--metric",
        action="append",
        default=None,
        help=f"a metric of the evaluations (repeatable; default: {', '.join(CURVE_METRICS)})",
    )
    parser.add_argument("--md", type=Path, default=None, help="also write the table here")
    parser.add_argument(
        "--bundle", type=Path, default=None, help="write the curves to DIR/LABEL/seedK.json"
    )
    args = parser.parse_args(argv)
    from furuta_gym.metrics import METRICS

    metrics = tuple(args.metric or CURVE_METRICS)
    unknown = [m for m in metrics if m not in METRICS and m != "return"]
    if unknown:
        parser.error(f"unknown metric {unknown[0]!r}; valid: return, {', '.join(METRICS)}")
    recipes: dict[str, list[Curve]] = {}
    for item in args.recipes:
        label, sep, spec = item.partition("=")
        if not sep or not label or not spec:
            parser.error(f"expected LABEL=RUN[,RUN...], got {item!r}")
        try:
            recipes[label] = load_curves(spec)
        except ValueError as exc:
            parser.error(str(exc))
        if not recipes[label]:
            parser.error(f"{label}: no runs")
    if args.bundle is not None:
        for path in _bundle(recipes, args.bundle):
            print(f"wrote {path}", file=sys.stderr)
    plot_seed_curves(recipes, args.out, metrics)
    table = spread_table(recipes, metrics)
    print(table)
    if args.md is not None:
        from furuta_gym.runinfo import atomic_write

        atomic_write(args.md, table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
