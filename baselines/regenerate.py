"""Regenerate or check the committed design table (:mod:`baselines.designs`).

Builds every committed design's controller afresh (the table not consulted) and either
rewrites ``baselines/designs.json`` or lists where the table is stale::

    python -m baselines.regenerate --write     # rewrite baselines/designs.json
    python -m baselines.regenerate             # check only: exit 1 if the table is stale

It lives apart from :mod:`baselines.designs` because it imports the controllers, which
import that module.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from baselines.designs import (
    COMMITTED_DTS,
    DESIGNS_PATH,
    FORMAT,
    RTOL,
    StaleDesignError,
    committed_table,
    encode,
    record,
    relative_difference,
)

__all__ = ["compute_designs", "main", "stale_rows"]


def compute_designs(
    dts: Sequence[float] = COMMITTED_DTS,
) -> dict[tuple[str, float], dict[str, np.ndarray]]:
    """Every committed design computed afresh (the table not consulted), at each Δt in ``dts``.

    Builds the policies' controllers themselves (``lqr``, ``hinf-pole``, ``hinf-delay``,
    ``lqg``, ``lqg-track``, ``swingup`` with its catch ``lqg-catch``), recording what each asks
    :func:`frozen` for, so the table's keys are exactly what the constructors look up.
    """
    from baselines.controllers import LQRController
    from baselines.hinf_delay import HInfDelayController
    from baselines.hinf_pole import HInfPoleController
    from baselines.lqg import LQGController
    from baselines.lqg_track import LQGTrackController
    from baselines.swingup import SwingUpController

    with record() as rec:
        for dt in dts:
            for cls in (
                LQRController,
                HInfPoleController,
                HInfDelayController,
                LQGController,
                LQGTrackController,
                SwingUpController,
            ):
                cls(dt=dt)
    return dict(rec)


def _document(designs: Mapping[tuple[str, float], Mapping[str, np.ndarray]]) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "about": "baselines/designs.py: committed design matrices (float.hex); regenerate with "
        "`python -m baselines.regenerate --write`",
        "designs": [
            {
                "name": name,
                "dt": float(dt).hex(),
                "matrices": {k: encode(v) for k, v in sorted(mats.items())},
            }
            for (name, dt), mats in sorted(designs.items())
        ],
    }


def stale_rows(
    designs: Mapping[tuple[str, float], Mapping[str, np.ndarray]],
    table: Mapping[tuple[str, float], Mapping[str, np.ndarray]],
) -> list[str]:
    """One line per difference between fresh ``designs`` and the committed ``table``
    (a design or matrix missing on either side, or differing by more than :data:`RTOL`)."""
    rows = []
    for key in sorted(set(designs) | set(table)):
        name = f"{key[0]} at Δt = {key[1]:g} s"
        if key not in table or key not in designs:
            rows.append(f"{name}: {'not in the table' if key not in table else 'no longer built'}")
            continue
        for m in sorted(set(designs[key]) | set(table[key])):
            if m not in designs[key] or m not in table[key]:
                side = "table" if m in table[key] else "code"
                rows.append(f"{name}: matrix {m} only in the {side}")
                continue
            d = relative_difference(designs[key][m], table[key][m])
            if not d <= RTOL:
                rows.append(f"{name}: {m} differs by {d:.2e} relative")
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m baselines.regenerate [--write]``: check (exit 1 if stale) or rewrite."""
    parser = argparse.ArgumentParser(
        prog="python -m baselines.regenerate", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--write", action="store_true", help="rewrite baselines/designs.json")
    args = parser.parse_args(argv)
    designs = compute_designs()
    if args.write:
        from furuta_gym.runinfo import atomic_write_json

        atomic_write_json(DESIGNS_PATH, _document(designs))
        committed_table.cache_clear()
        print(f"wrote {len(designs)} designs to {DESIGNS_PATH.name}")
        return 0
    try:
        rows = stale_rows(designs, committed_table())
    except StaleDesignError as exc:
        print(f"designs: {exc}", file=sys.stderr)
        return 1
    for row in rows:
        print(f"designs: {row}", file=sys.stderr)
    if rows:
        print(
            "designs: the table is stale: `python -m baselines.regenerate --write`", file=sys.stderr
        )
        return 1
    print(f"designs: {len(designs)} committed designs agree within {RTOL:g}")
    return 0


if __name__ == "__main__":
    # Run the imported module's main: the constructors call baselines.designs.frozen, whose
    # recording state is that module's.
    sys.exit(main())
