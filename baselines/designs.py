"""Committed designs: the baselines' matrices, stored bit for bit in ``designs.json``.

Every baseline design comes out of LAPACK/BLAS (scipy's Riccati solvers, ``numpy.linalg``,
cvxpy's solve), and OpenBLAS picks its kernel for the CPU at run time: the last bits of the
matrices differ between kernels (measured on main before this table, lqr ~1e-16, lqg ~1e-11,
hinf-pole ~4e-7 relative; ``make check-kernels``). The per-step products never use BLAS
(:func:`baselines.controllers.row_products`), so these matrices were the last
kernel-dependent bits of a policy's torque.

``designs.json`` (next to this module) holds, for every design a policy builds at the
settings the envs and scenarios use (the control period Δt = 10 ms, :data:`COMMITTED_DTS`;
the torque limit and the env's delay never enter a matrix), the matrices exactly as this
project computed them when the table was written (floats as ``float.hex()``, which
round-trip exactly). A design constructor asks :func:`frozen` for its matrices:

* at a committed setting it computes the design as always, checks it agrees with the table
  within :data:`RTOL` (norm-wise relative, per matrix) and returns the *committed* bits;
  a disagreement raises :class:`StaleDesignError` (a code change altered the design: the
  table must be regenerated, never silently kept);
* at any other setting (another Δt, weights, region, delay) it returns its computation.

Designs committed (name: matrices): ``lqr`` (K), ``hinf-pole`` (K), ``hinf-delay``, ``lqg``
and ``lqg-catch`` (Ac, Bc, Cc, Dc and ``rest``, the start-of-episode map
``(I − Ac)⁻¹ Bc`` of :class:`baselines.controllers.StateSpaceController`), ``lqg-track``
(its reference: Eg, Ec, Wg, Wc, Wng, Wnc, Bu, Bw and the coil model; its loop runs ``lqg``'s
entry). ``hinf`` (16) and ``hinf-ideal`` build their matrices
from the paper's constants with scalar arithmetic only (no BLAS) and need no entry.

Regenerate the table after a deliberate design change (and say so in the CHANGELOG) with
:mod:`baselines.regenerate`, which builds every design's controller (so this module imports
no controller, and no import cycle forms)::

    python -m baselines.regenerate --write     # rewrite baselines/designs.json
    python -m baselines.regenerate             # check only: exit 1 if the table is stale
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "COMMITTED_DTS",
    "DESIGNS_PATH",
    "RTOL",
    "StaleDesignError",
    "committed_table",
    "frozen",
    "relative_difference",
]

#: The table, shipped with the package.
DESIGNS_PATH = Path(__file__).with_name("designs.json")

#: Largest norm-wise relative difference between a fresh design and its committed matrix.
#: The LMI design (``hinf-pole``, an interior-point solve) differs by up to 5.8e-7 between
#: OpenBLAS kernels (Haswell, Sandybridge, Nehalem; the Riccati designs by 1e-16 to 3e-11),
#: so the limit leaves a margin of 170× for CPUs not measured (AVX-512's SkylakeX kernel),
#: while any real change of a design (a weight, a model parameter) moves its matrices by far
#: more than 1e-4.
RTOL = 1e-4

#: The control periods (s) the envs and scenarios build designs for (``control_hz`` = 100).
COMMITTED_DTS: tuple[float, ...] = (0.01,)

#: The table's format version.
FORMAT = 1

#: While :func:`baselines.regenerate.compute_designs` runs: the fresh matrices recorded,
#: the table not consulted.
_recording: dict[tuple[str, float], dict[str, np.ndarray]] | None = None


class StaleDesignError(RuntimeError):
    """A design's fresh computation no longer agrees with its committed matrices."""


def relative_difference(a: Any, b: Any) -> float:
    """Norm-wise relative difference ``max|a − b| / max(max|a|, max|b|)`` of two arrays.

    0 when both are zero; ``inf`` when the shapes differ or either holds a non-finite value.
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return math.inf
    scale = max(float(np.max(np.abs(x), initial=0.0)), float(np.max(np.abs(y), initial=0.0)))
    diff = float(np.max(np.abs(x - y), initial=0.0))
    return 0.0 if diff == 0.0 else diff / scale


def encode(M: np.ndarray) -> dict[str, Any]:
    M = np.asarray(M, dtype=np.float64)
    return {"shape": list(M.shape), "hex": [float(v).hex() for v in M.reshape(-1)]}


def _decode(entry: Mapping[str, Any]) -> np.ndarray:
    values = np.array([float.fromhex(v) for v in entry["hex"]], dtype=np.float64)
    return values.reshape(tuple(entry["shape"]))


@functools.lru_cache(maxsize=1)
def committed_table() -> dict[tuple[str, float], dict[str, np.ndarray]]:
    """The committed designs, ``{(name, Δt): {matrix name: array}}``, read once.

    Raises
    ------
    StaleDesignError
        If ``designs.json`` is missing or unreadable.
    """
    try:
        doc = json.loads(DESIGNS_PATH.read_text())
        if doc.get("format") != FORMAT:
            raise ValueError(f"format {doc.get('format')!r}, expected {FORMAT}")
        return {
            (d["name"], float.fromhex(d["dt"])): {k: _decode(v) for k, v in d["matrices"].items()}
            for d in doc["designs"]
        }
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise StaleDesignError(
            f"cannot read the committed designs {DESIGNS_PATH.name} ({exc}); regenerate it with "
            "`python -m baselines.regenerate --write`"
        ) from exc


def frozen(name: str, dt: float, fresh: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The matrices of design ``name`` at control period ``dt``: committed bits if committed.

    Parameters
    ----------
    name : str
        The design (``"lqr"``, ``"lqg"``, ...). Call only with the design's default
        parameters: the table knows a design by its name and Δt alone.
    dt : float
        Control period, s.
    fresh : mapping of str to ndarray
        The design's matrices as just computed.

    Returns
    -------
    dict of str to ndarray
        Copies of the committed matrices if ``(name, dt)`` is in the table, else of ``fresh``.

    Raises
    ------
    StaleDesignError
        If the table holds ``(name, dt)`` but a matrix is missing, extra, or differs from the
        fresh one by more than :data:`RTOL` (regenerate with ``python -m baselines.regenerate
        --write``).
    """
    dt = float(dt)
    fresh = {k: np.array(v, dtype=np.float64) for k, v in fresh.items()}
    if _recording is not None:
        _recording[(name, dt)] = fresh
        return fresh
    table = committed_table()
    if (name, dt) not in table:
        return fresh
    stored = table[(name, dt)]
    fix = "regenerate the table with `python -m baselines.regenerate --write`"
    if set(stored) != set(fresh):
        raise StaleDesignError(
            f"design {name!r} at Δt = {dt:g} s has matrices {sorted(fresh)}, the committed "
            f"table {sorted(stored)}: {fix}"
        )
    for key, value in fresh.items():
        d = relative_difference(stored[key], value)
        if not d <= RTOL:
            raise StaleDesignError(
                f"design {name!r} at Δt = {dt:g} s: {key} differs from the committed table by "
                f"{d:.2e} relative (> {RTOL:g}); the design changed: {fix}"
            )
    return {k: v.copy() for k, v in stored.items()}


@contextlib.contextmanager
def record() -> Iterator[dict[tuple[str, float], dict[str, np.ndarray]]]:
    global _recording
    previous, _recording = _recording, {}
    try:
        yield _recording
    finally:
        _recording = previous
