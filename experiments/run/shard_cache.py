"""Finished evaluation shards kept on disk, so that a killed run replays none of them.

``furuta compare`` keeps each shard's episodes (:class:`experiments.run.rollout.Shard`)
under ``OUT/.shards/`` as soon as it has them; a rerun after a kill loads the
shards found there instead of playing them again, and the folder is removed
once the report is written. A shard's file is named by a hash of everything
its episodes depend on: the package version, the code that plays them (a digest of every
source file of furuta_gym, baselines and agents, and of the committed design table, so that an
edited baseline or env never meets the shards of the code before it), the metrics' names, the
policy (a baseline's name, or the bytes of every file at the top of a run directory), each
scenario's definition (:meth:`experiments.protocol.scenarios.Scenario.key`, name and episode
count) and what is kept (traces, observer estimates). A changed policy or
scenario so never meets an old file. Custom policy objects are not cached.

The files are NumPy ``.npz`` archives read with ``allow_pickle=False``
(arrays, and one JSON string for the rest): loading one runs no code.
Arrays round-trip bit for bit, so cached episodes equal played ones.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from furuta_gym.runinfo import atomic_open, remove_orphan_temp_files

__all__ = ["ShardCache", "code_digest"]

#: bump when the file layout changes
FORMAT = 1


class ShardCache:
    """A folder of finished shards.

    Parameters
    ----------
    directory : path
        Created on the first save.
    """

    def __init__(self, directory: str | os.PathLike[str]) -> None:
        self.directory = Path(directory)
        remove_orphan_temp_files(self.directory)  # a killed save's (ours only, of dead pids)

    def key(self, shard: Any) -> str | None:
        """The hash naming ``shard``'s file, or None when it cannot be cached (a custom
        policy, or a run directory that cannot be read)."""
        from furuta_gym import __version__
        from furuta_gym.metrics import METRICS

        spec = shard.spec
        if spec.kind == "custom":
            return None
        policy: list[Any] = [spec.kind, spec.label, spec.sources[shard.index]]
        if spec.kind == "agent":
            try:
                policy.append(_files_digest(Path(spec.sources[shard.index])))
            except OSError:
                return None
        scenarios = [
            [s.key(), s.name, s.episodes if shard.episodes is None else shard.episodes]
            for s in shard.scenarios
        ]
        # the metric names too: a shard of older code (no "navigated") is played again
        what = [FORMAT, __version__, code_digest(), list(METRICS), policy, scenarios]
        what.append(list(shard.keep))
        text = json.dumps([*what, shard.estimates], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def _path(self, key: str) -> Path:
        return self.directory / f"{key}.npz"

    def has(self, shard: Any) -> bool:
        """Whether a file holds the shard (see :meth:`load`)."""
        key = self.key(shard)
        return key is not None and self._path(key).is_file()

    def load(self, shard: Any) -> list[Any] | None:
        """The shard's EpisodeSets if a file holds them, else None (also for a damaged file)."""
        key = self.key(shard)
        if key is None or not self._path(key).is_file():
            return None
        try:
            with np.load(self._path(key), allow_pickle=False) as data:
                return _decode(data)
        except (OSError, ValueError, KeyError):
            return None

    def save(self, shard: Any, sets: list[Any]) -> None:
        """Keep ``sets`` as the shard's (atomically: a kill leaves the old state or the new)."""
        key = self.key(shard)
        if key is None:
            return
        self.directory.mkdir(parents=True, exist_ok=True)
        # (Any-valued for numpy's stubs, where ** could also fill allow_pickle)
        arrays: dict[str, Any] = _encode(sets)
        with atomic_open(self._path(key), "wb") as f:
            np.savez(f, **arrays)

    def clear(self) -> None:
        """Remove the folder."""
        shutil.rmtree(self.directory, ignore_errors=True)


@functools.cache
def code_digest() -> str:
    """sha256 over the paths and bytes of the code an episode depends on: every ``.py`` file of
    :mod:`furuta_gym`, :mod:`baselines` and :mod:`agents`, and ``baselines/designs.json``.

    Computed once per process (about a hundred small files)."""
    import agents
    import baselines
    import furuta_gym

    h = hashlib.sha256()
    for package in (furuta_gym, baselines, agents):
        assert package.__file__ is not None  # regular packages, never namespace ones
        root = Path(package.__file__).resolve().parent
        files = sorted([*root.rglob("*.py"), *root.glob("designs.json")])
        for f in files:
            h.update(f"{package.__name__}/{f.relative_to(root).as_posix()}".encode() + b"\0")
            h.update(f.read_bytes())
    return h.hexdigest()


def _files_digest(path: Path) -> str:
    """sha256 over the names and bytes of the regular files at the top of ``path``."""
    h = hashlib.sha256()
    for f in sorted(p for p in path.iterdir() if p.is_file()):
        h.update(f.name.encode() + b"\0")
        with open(f, "rb") as stream:
            for block in iter(lambda: stream.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def _encode(sets: list[Any]) -> dict[str, np.ndarray]:
    meta: list[dict[str, Any]] = []
    arrays: dict[str, np.ndarray] = {}
    for j, s in enumerate(sets):
        entry: dict[str, Any] = {
            "scenario": s.scenario,
            "policy": s.policy,
            "source": s.source,
            "train_seed": s.train_seed,
            "metrics": list(s.metrics),
            "traces": {},
            "estimates": sorted(s.estimates),
            "observations": sorted(s.observations),
        }
        for name in ("episode", "seed", "steps"):
            arrays[f"{j}/{name}"] = np.asarray(getattr(s, name))
        for k, name in enumerate(s.metrics):
            arrays[f"{j}/metric/{k}"] = np.asarray(s.metrics[name])
        for i, trace in s.traces.items():
            scalars = {}
            for f in dataclasses.fields(trace):
                value = getattr(trace, f.name)
                if isinstance(value, np.ndarray):
                    arrays[f"{j}/trace/{i}/{f.name}"] = value
                else:
                    scalars[f.name] = value.item() if isinstance(value, np.generic) else value
            entry["traces"][str(i)] = scalars
        for i, value in s.estimates.items():
            arrays[f"{j}/estimates/{i}"] = value
        for i, value in s.observations.items():
            arrays[f"{j}/observations/{i}"] = value
        meta.append(entry)
    arrays["meta"] = np.array(json.dumps(meta))
    return arrays


def _decode(data: Any) -> list[Any]:
    from experiments.run.rollout import EpisodeSet
    from furuta_gym.metrics import EpisodeTrace

    out = []
    array_fields = {
        f.name for f in dataclasses.fields(EpisodeTrace) if f.name not in _TRACE_SCALARS
    }
    for j, entry in enumerate(json.loads(str(data["meta"]))):
        traces = {}
        for i, scalars in entry["traces"].items():
            values = {name: data[f"{j}/trace/{i}/{name}"] for name in array_fields}
            traces[int(i)] = EpisodeTrace(**values, **scalars)
        out.append(
            EpisodeSet(
                scenario=entry["scenario"],
                policy=entry["policy"],
                source=entry["source"],
                train_seed=entry["train_seed"],
                episode=data[f"{j}/episode"],
                seed=data[f"{j}/seed"],
                steps=data[f"{j}/steps"],
                metrics={name: data[f"{j}/metric/{k}"] for k, name in enumerate(entry["metrics"])},
                traces=traces,
                estimates={int(i): data[f"{j}/estimates/{i}"] for i in entry["estimates"]},
                observations={int(i): data[f"{j}/observations/{i}"] for i in entry["observations"]},
            )
        )
    return out


#: EpisodeTrace fields that are not arrays
_TRACE_SCALARS = ("dt", "terminated", "torque_limit", "horizon", "command0", "theta2_limit")
