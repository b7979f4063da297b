"""The lean result set: every episode's metrics in one compressed NumPy archive.

``furuta compare`` (and ``furuta leaderboard``) keep one row per (policy
source × scenario × episode) in ``episodes.npz``: the identifying columns
(policy, source, scenario as small integer codes into name tables,
train_seed, episode, seed, steps; ``set_rows``: the rows of each set, in order) and every metric of
:data:`furuta_gym.metrics.METRICS` as float32, one array per column. The
full comparison (about 64,000 episodes, 18 metrics) takes about 2 MB. The
summary rows and the paired comparisons of
:func:`experiments.protocol.aggregate.summarize_sets` are computed from it on demand
(:func:`read_result_set`), and :mod:`experiments.protocol.ranking` ranks from it.

Why compressed NumPy rather than Parquet: the table is small (one number
type, a few string tables), NumPy is already a dependency (pyarrow would be
a 40 MB one for this file alone), ``np.load(..., allow_pickle=False)`` runs
no code on load, and the archive is written byte for byte the same on every
run: each member is a ``.npy`` array deflated at level 9 in a zip whose
timestamps, permissions and order are fixed (:func:`episodes_archive`).

float32: the metrics are rounded to float32 *before* anything is computed
from them (:func:`float32_metrics`), in ``furuta compare`` as in ``furuta
leaderboard``, so a board ranked from the file equals the board of the run
that wrote it, bit for bit.
"""

from __future__ import annotations

import dataclasses
import io
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.protocol.records import EpisodeSet

__all__ = [
    "EPISODES_FILE",
    "FORMAT",
    "episodes_archive",
    "float32_metrics",
    "read_episodes",
]

#: the archive's name in a result directory
EPISODES_FILE = "episodes.npz"
#: the archive's layout (bumped on any incompatible change)
FORMAT = "furuta-gym/episodes/1"
#: a fixed timestamp for every member (the zip format's earliest date): no run's clock
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
#: train_seed of a source without one (a baseline)
_NO_SEED = -1


def float32_metrics(sets: Sequence[EpisodeSet]) -> list[EpisodeSet]:
    """The sets with every metric rounded to float32 (held as float64 arrays).

    What :data:`EPISODES_FILE` stores; applied to the episodes of a run before
    any statistic, so the statistics of the run and of the file are the same.
    Traces are kept as they are.
    """
    return [
        dataclasses.replace(
            s,
            metrics={
                m: np.asarray(v, dtype=np.float32).astype(np.float64) for m, v in s.metrics.items()
            },
        )
        for s in sets
    ]


def _codes(values: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """(int16 codes, the name table in order of first appearance)."""
    table = list(dict.fromkeys(values))
    if len(table) > np.iinfo(np.int16).max:
        raise ValueError(f"too many distinct names for the archive: {len(table)}")
    index = {v: i for i, v in enumerate(table)}
    return np.array([index[v] for v in values], dtype=np.int16), np.array(table, dtype=str)


def episodes_archive(
    sets: Sequence[EpisodeSet], metrics: Sequence[str], source_name: Any = str
) -> bytes:
    """The bytes of :data:`EPISODES_FILE` for ``sets`` (rows in the order of the sets).

    Parameters
    ----------
    sets : sequence of EpisodeSet
    metrics : sequence of str
        The metric columns, in order (every set must have them).
    source_name : callable
        How a source is recorded (``furuta compare``: a portable path, no machine's
        absolute one; :func:`agents.config.portable_path`).

    The same sets give the same bytes: members in a fixed order, each a
    ``.npy`` array deflated at level 9, with a fixed timestamp and mode.
    """
    n = [len(s.episode) for s in sets]
    policy, policies = _codes([s.policy for s in sets for _ in range(len(s.episode))])
    source, sources = _codes([str(source_name(s.source)) for s in sets for _ in s.episode])
    scenario, scenarios = _codes([s.scenario for s in sets for _ in s.episode])
    columns: dict[str, np.ndarray] = {
        "format": np.array(FORMAT),
        "policies": policies,
        "sources": sources,
        "scenarios": scenarios,
        "metrics": np.array(list(metrics), dtype=str),
        "set_rows": np.array(n, dtype=np.int32),
        "policy": policy,
        "source": source,
        "scenario": scenario,
        "train_seed": np.repeat(
            np.array(
                [_NO_SEED if s.train_seed is None else int(s.train_seed) for s in sets],
                dtype=np.int32,
            ),
            n,
        ),
        "episode": _cat([s.episode for s in sets], np.int32),
        "seed": _cat([s.seed for s in sets], np.int64),
        "steps": _cat([s.steps for s in sets], np.int32),
    }
    for m in metrics:
        columns[f"metric_{m}"] = _cat([s.metrics[m] for s in sets], np.float32)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as archive:
        for name, array in columns.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asarray(array, order="C"), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # unix, on every platform
            info.external_attr = 0o644 << 16
            archive.writestr(info, member.getvalue(), compresslevel=9)
    return buf.getvalue()


def _cat(arrays: Sequence[np.ndarray], dtype: Any) -> np.ndarray:
    if not arrays:
        return np.zeros(0, dtype=dtype)
    return np.concatenate([np.asarray(a) for a in arrays]).astype(dtype)


def read_episodes(path: str | Path) -> tuple[list[EpisodeSet], list[str]]:
    """The EpisodeSets of an :data:`EPISODES_FILE` and its metric names.

    One set per entry of the archive's ``set_rows`` (its rows, consecutive, of one
    policy source and scenario), in file order; metrics as float64 arrays of the
    stored float32 values; no traces. Loading runs no code (``allow_pickle=False``).

    Raises
    ------
    ValueError
        The file is not such an archive (another format, a missing column).
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            columns = {name: data[name] for name in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not an episode archive ({exc})") from None
    if str(columns.get("format", "")) != FORMAT:
        raise ValueError(f"{path}: not an episode archive of format {FORMAT}")
    try:
        metrics = [str(m) for m in columns["metrics"]]
        policies, sources, scenarios = (
            [str(x) for x in columns[k]] for k in ("policies", "sources", "scenarios")
        )
        codes = np.stack([columns["policy"], columns["source"], columns["scenario"]], axis=1)
        set_rows = columns["set_rows"].astype(np.int64)
        values = {m: columns[f"metric_{m}"].astype(np.float64) for m in metrics}
        train_seed, episode = columns["train_seed"], columns["episode"]
        seed, steps = columns["seed"], columns["steps"]
    except KeyError as exc:
        raise ValueError(f"{path}: the episode archive has no column {exc}") from None
    if set_rows.sum() != len(codes) or (set_rows < 0).any():
        raise ValueError(f"{path}: the episode archive's set sizes do not add up to its rows")
    ends = np.cumsum(set_rows)
    out = []
    for a, b in zip((ends - set_rows).tolist(), ends.tolist(), strict=True):
        if np.any(codes[a:b] != codes[a]):
            raise ValueError(f"{path}: an episode set of the archive mixes policies or scenarios")
        p, s, c = (int(x) for x in codes[a])
        seed_value = int(train_seed[a])
        out.append(
            EpisodeSet(
                scenario=scenarios[c],
                policy=policies[p],
                source=sources[s],
                train_seed=None if seed_value == _NO_SEED else seed_value,
                episode=episode[a:b].astype(int),
                seed=seed[a:b].astype(np.int64),
                steps=steps[a:b].astype(int),
                metrics={m: values[m][a:b].copy() for m in metrics},
            )
        )
    return out, metrics
