"""Pretrained agents shipped inside the package, as policies by name (like the baselines).

Each shipped agent is one or more training seeds of one recipe, stored under
``agents/pretrained/<name>-seed<k>/`` in the safe policy format (weights and
JSON, never a pickle: ``policy.json``, ``policy.pt``) with the run's
``metadata.json`` (recipe and hyperparameters, env options, steps, training
wall time, seed, git commit, and ``command``: the portable ``furuta train``
command line that made it) and its ``evaluations.json`` (the learning
curve). Each is a complete run of its command: ``furuta reproduce --agent
NAME`` retrains it and checks that ``policy.pt`` comes out identical.
``furuta evaluate --policy ppo-residual-lqr`` pools the seeds;
``furuta evaluate --list-policies`` lists them; :func:`shipped` finds them.

:func:`ship` copies the safe files of trained run snapshots into the
package; it refuses snapshots that only have Stable-Baselines3's pickled
files (convert them first with ``furuta export-policy``).
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

from agents.rundir import RunError

__all__ = ["PRETRAINED_DIR", "SAFE_FILES", "describe", "ship", "shipped"]

#: where the shipped agents live
PRETRAINED_DIR = Path(__file__).parent / "pretrained"
#: the files a shipped snapshot holds (the first two are the safe policy format)
SAFE_FILES = ("policy.json", "policy.pt", "metadata.json")
_PICKLES = ("model.zip", "vecnormalize.pkl", "replay_buffer.pkl")
_NAME = re.compile(r"^(?P<name>[a-z0-9][a-z0-9_-]*?)-seed(?P<seed>\d+)$")


def shipped(directory: Path | None = None) -> dict[str, tuple[Path, ...]]:
    """Shipped agent name -> its seed directories (by seed), for every complete one."""
    directory = PRETRAINED_DIR if directory is None else Path(directory)
    found: dict[str, list[tuple[int, Path]]] = {}
    if not directory.is_dir():
        return {}
    for path in sorted(directory.iterdir()):
        match = _NAME.match(path.name)
        if match is None or not all((path / f).is_file() for f in SAFE_FILES):
            continue
        found.setdefault(match["name"], []).append((int(match["seed"]), path))
    return {name: tuple(p for _, p in sorted(seeds)) for name, seeds in sorted(found.items())}


def describe(paths: tuple[Path, ...]) -> str:
    """One line about a shipped agent: algorithm, residual, env, steps, seeds, wall time."""
    metas = [_metadata(p) for p in paths]
    first = metas[0]
    residual = f" + {first['residual']}" if first.get("residual") else ""
    steps = sorted({int(m.get("timesteps_done") or 0) for m in metas})
    walls = [float(m.get("wall_time_s") or 0.0) / 60 for m in metas]
    obs = first.get("observation") or {}
    extras = [f"history {obs['history']}"] if obs.get("history") else []
    if obs.get("mask_theta1"):
        extras.append("θ1 masked")
    return (
        f"{first.get('algorithm', '?')}{residual} on {first.get('env_id', '?')}, "
        f"{len(metas)} seeds, {'/'.join(f'{s:,}' for s in steps)} steps, "
        f"{min(walls):.1f}-{max(walls):.1f} min each"
        + (f" ({', '.join(extras)})" if extras else "")
    )


def _metadata(path: Path) -> dict[str, Any]:
    try:
        return json.loads((path / "metadata.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise RunError(f"{path}: no readable metadata.json") from None


def ship(name: str, snapshots: list[Path], directory: Path | None = None) -> list[Path]:
    """Copy the safe files of ``snapshots`` (one per training seed) as shipped agent ``name``.

    Parameters
    ----------
    name : str
        The policy name (lower case, digits, ``-`` and ``_``; not a baseline's).
    snapshots : list of Path
        Run snapshot directories (a run, its ``best/``, a checkpoint) holding
        the safe policy files; the run's ``evaluations.json`` is copied too,
        from the snapshot or its run directory.
    directory : Path, optional
        Where to put them (default :data:`PRETRAINED_DIR`).

    Returns
    -------
    list of Path
        The new ``<name>-seed<k>`` directories.

    Raises
    ------
    RunError
        A snapshot lacks the safe files, or two snapshots have the same seed.
    """
    if not re.fullmatch(r"[a-z0-9][a-z0-9_-]*", name) or "-seed" in name:
        raise ValueError(f"bad shipped agent name {name!r}")
    directory = PRETRAINED_DIR if directory is None else Path(directory)
    out, seeds = [], set()
    for snap in map(Path, snapshots):
        missing = [f for f in SAFE_FILES if not (snap / f).is_file()]
        if missing:
            raise RunError(
                f"{snap} lacks {', '.join(missing)}: convert it with `furuta export-policy {snap}`"
            )
        seed = int(_metadata(snap)["seed"])
        if seed in seeds:
            raise RunError(f"two snapshots of seed {seed}")
        seeds.add(seed)
        target = directory / f"{name}-seed{seed}"
        if target.exists():
            shutil.rmtree(target)
        target.mkdir(parents=True)
        for f in SAFE_FILES:
            shutil.copy2(snap / f, target / f)
        for source in (snap / "evaluations.json", snap.parent / "evaluations.json"):
            if source.is_file():
                shutil.copy2(source, target / "evaluations.json")
                break
        assert not any((target / p).exists() for p in _PICKLES)
        out.append(target)
    return out
