"""Retrain a shipped agent from the command its metadata records, and compare the result.

Every shipped agent (:mod:`agents.pretrained`) records in its ``metadata.json``
the portable ``furuta train ...`` command that made it (``command``: the
recipe file and entry, the seed, the full budget; see
:func:`agents.train.train_command`). :func:`reproduce` runs that command in a
temporary directory and compares the SHA-256 of the new ``policy.pt`` (of its
``best/`` when the shipped seed is a run's best snapshot) with the shipped
one's: equal bytes mean the same network, bit for bit. When they differ it
plays both on the nominal scenarios of the agent's task (``hold``, ``pulses``,
``operator``; or ``swingup``) and prints the metric means side by side.
``furuta reproduce --agent NAME [--seed K]`` is the command line.
"""

from __future__ import annotations

import argparse
import shlex
import tempfile
import time
from pathlib import Path
from typing import Any, NoReturn

__all__ = ["NOMINAL_METRICS", "Outcome", "recorded_config", "reproduce", "select"]

#: The metrics :func:`reproduce` compares when the weights differ (those finite on the task).
NOMINAL_METRICS = (
    "fell",
    "held",
    "rms_theta2",
    "steady_rms_theta2",
    "rms_tracking",
    "rms_torque",
    "swung_up",
    "time_to_upright",
    "work",
)


class _Parser(argparse.ArgumentParser):
    """An argparse parser that raises instead of exiting (a recorded command is data)."""

    def error(self, message: str) -> NoReturn:
        raise ValueError(message)


def recorded_config(meta: dict[str, Any]) -> Any:
    """The :class:`~agents.config.TrainConfig` a run's recorded ``command`` stands for.

    Parsed by the train command's own parser (:mod:`experiments.cli.train`),
    so the command means what ``furuta train`` would make of it.

    Raises
    ------
    ValueError
        No command recorded, not a ``furuta train`` command, or options the
        train command rejects.
    """
    from experiments.cli.train import _config, add_arguments
    from experiments.errors import UsageError

    command = meta.get("command")
    if not isinstance(command, str) or not command.strip():
        raise ValueError("its metadata records no command (trained before commands were kept)")
    argv = shlex.split(command)
    if argv[:2] != ["furuta", "train"]:
        raise ValueError(f"its recorded command is not `furuta train ...`: {command!r}")
    parser = _Parser(prog="furuta train")
    add_arguments(parser)
    try:
        return _config(parser.parse_args(argv[2:]))
    except UsageError as exc:
        raise ValueError(f"its recorded command {command!r}: {exc}") from None


def select(name: str, seed: int | None, directory: Path | None = None) -> list[tuple[int, Path]]:
    """The shipped seed directories of agent ``name`` (every seed, or just ``seed``).

    Raises
    ------
    LookupError
        Unknown name or seed; the message lists the shipped agents and their seeds.
    """
    from agents.pretrained import shipped

    agents = {
        n: [(int(p.name.rsplit("-seed", 1)[1]), p) for p in paths]
        for n, paths in shipped(directory).items()
    }
    listing = "; ".join(
        f"{n} (seed{'s' if len(s) > 1 else ''} {', '.join(str(k) for k, _ in s)})"
        for n, s in agents.items()
    )
    if name not in agents:
        raise LookupError(f"no shipped agent {name!r}; shipped: {listing or 'none'}")
    seeds = agents[name]
    if seed is None:
        return seeds
    chosen = [(k, p) for k, p in seeds if k == seed]
    if not chosen:
        raise LookupError(
            f"{name} has no seed {seed}; shipped seeds: {', '.join(str(k) for k, _ in seeds)}"
        )
    return chosen


class Outcome:
    """What one reproduction found.

    Attributes
    ----------
    name : str
        ``<agent>-seed<k>``.
    identical : bool
        The retrained ``policy.pt`` has the shipped one's SHA-256.
    shipped_sha256, new_sha256 : str
    seconds : float
        Wall time of the retraining, s.
    differences : list of (scenario, metric, shipped mean, retrained mean)
        On the nominal scenarios, when not identical.
    """

    def __init__(self, name: str, shipped_sha256: str, new_sha256: str, seconds: float) -> None:
        self.name = name
        self.shipped_sha256 = shipped_sha256
        self.new_sha256 = new_sha256
        self.seconds = seconds
        self.identical = shipped_sha256 == new_sha256
        self.differences: list[tuple[str, str, float, float]] = []


def _nominal_differences(
    shipped_dir: Path, new_dir: Path, episodes: int | None
) -> list[tuple[str, str, float, float]]:
    """Metric means of the shipped and the retrained policy on the task's nominal scenarios."""
    import math

    from experiments.protocol.scenarios import MAIN, SWINGUP
    from experiments.run.rollout import PolicySource, parse_policy, plays, run_episodes

    old, new = parse_policy(str(shipped_dir)), parse_policy(str(new_dir))
    rows = []
    for scenario in (*MAIN, SWINGUP):
        if not plays(old, scenario):
            continue
        a = run_episodes(PolicySource(old).for_env, scenario, episodes).metrics
        b = run_episodes(PolicySource(new).for_env, scenario, episodes).metrics
        for metric in NOMINAL_METRICS:
            if metric not in a or metric not in b:
                continue
            x, y = _finite_mean(a[metric]), _finite_mean(b[metric])
            if math.isfinite(x) or math.isfinite(y):
                rows.append((scenario.name, metric, x, y))
    return rows


def _finite_mean(values: Any) -> float:
    """The mean of the finite values (NaN when none: a metric undefined on the scenario)."""
    import numpy as np

    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(values.mean()) if values.size else float("nan")


def reproduce(
    name: str,
    seed: int | None = None,
    *,
    directory: Path | None = None,
    progress_bar: bool = False,
    episodes: int | None = None,
    timesteps: int | None = None,
) -> list[Outcome]:
    """Retrain agent ``name`` (every seed, or ``seed``) from its recorded command.

    Parameters
    ----------
    name : str
        A shipped agent (``agents.pretrained.shipped()``).
    seed : int, optional
        One training seed; None: every shipped seed.
    directory : Path, optional
        Where the shipped agents are (default ``agents/pretrained``).
    progress_bar : bool
        Show the training's progress bar.
    episodes : int, optional
        Episodes per nominal scenario when the weights differ (default: the scenario's).
    timesteps : int, optional
        Replace the recorded budget (for tests only: a shorter run cannot be identical).

    Returns
    -------
    list of Outcome
        One per seed, printed as it completes.

    Raises
    ------
    LookupError
        Unknown name or seed.
    ValueError
        A seed's metadata records no usable command.
    """
    import dataclasses

    from agents import train
    from agents.config import project_file
    from agents.pretrained import _metadata
    from agents.rundir import BEST_DIR
    from furuta_gym.runinfo import sha256

    outcomes = []
    for _, path in select(name, seed, directory):
        meta = _metadata(path)
        try:
            config = recorded_config(meta)
        except ValueError as exc:
            raise ValueError(f"{path.name}: {exc}") from None
        if config.hyperparams is not None:
            config.hyperparams = project_file(config.hyperparams)
        print(f"{path.name}: retraining with `{meta['command']}`", flush=True)
        with tempfile.TemporaryDirectory(prefix="furuta-reproduce-") as tmp:
            config = dataclasses.replace(
                config,
                out=Path(tmp) / "run",
                progress_bar=progress_bar,
                timesteps=config.timesteps if timesteps is None else timesteps,
            )
            start = time.perf_counter()
            run_dir = train(config)
            seconds = time.perf_counter() - start
            # A shipped best/ snapshot (status "best": the run's own choice among its periodic
            # evaluations) is compared with the retrained run's best/.
            made = run_dir / BEST_DIR if meta.get("status") == "best" else run_dir
            outcome = Outcome(
                path.name, sha256(path / "policy.pt"), sha256(made / "policy.pt"), seconds
            )
            if not outcome.identical:
                outcome.differences = _nominal_differences(path, made, episodes)
        _print(outcome)
        outcomes.append(outcome)
    return outcomes


def _print(outcome: Outcome) -> None:
    if outcome.identical:
        print(
            f"{outcome.name}: identical (policy.pt SHA-256 {outcome.shipped_sha256[:12]}…, "
            f"retrained in {outcome.seconds:.0f} s)"
        )
        return
    print(
        f"{outcome.name}: DIFFERENT policy.pt (shipped SHA-256 {outcome.shipped_sha256[:12]}…, "
        f"retrained {outcome.new_sha256[:12]}…, {outcome.seconds:.0f} s); "
        "means on the nominal scenarios:"
    )
    print(f"  {'scenario':<10} {'metric':<18} {'shipped':>12} {'retrained':>12} {'difference':>12}")
    for scenario, metric, x, y in outcome.differences:
        print(f"  {scenario:<10} {metric:<18} {x:>12.6g} {y:>12.6g} {y - x:>+12.3g}")


def run(args: argparse.Namespace) -> int:
    """``furuta reproduce --agent NAME [--seed K]``: 0 if every seed is identical, else 1."""
    import sys

    from agents import TrainingDiverged
    from experiments.errors import UsageError

    try:
        outcomes = reproduce(args.agent, args.seed, progress_bar=sys.stderr.isatty())
    except LookupError as exc:
        raise UsageError(str(exc.args[0])) from None
    except (ValueError, TrainingDiverged) as exc:  # a bad recorded command, a failed run
        print(f"furuta reproduce: error: {exc}", file=sys.stderr)
        return 1
    same = sum(o.identical for o in outcomes)
    print(f"{same} of {len(outcomes)} seed(s) identical")
    return 0 if same == len(outcomes) else 1
