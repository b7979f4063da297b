"""Issue 24's seed gate: does every training seed of a recipe pass, under protocol v3?

A recipe ships only if **every** seed passes (issue 24). Each source (a run directory, one
training seed; or a baseline) plays the quick comparison's scenarios plus the delay family
(:data:`SCENARIOS`: the scenarios of ``furuta evaluate --scenario quick --scenario delay``,
the same episodes as the report) and passes when:

* ``no fall``: no episode of hold, pulses and operator falls;
* ``MC falls``: at most :data:`MAX_MC_FALL_RATE` (1 %) of the Monte Carlo episodes fall;
* ``navigated``: at least :data:`MIN_NAVIGATED` (90 %) of the nominal operator episodes are
  navigated (protocol v3: held, and the disk followed the commands);
* ``sweeps``: on every level of the robustness sweeps (the quick subset of the m_w, w0,
  angle_noise families and the delay family: the "held-out-style conditions"), the mean
  RMS tracking over the surviving episodes is at most :data:`MAX_SWEEP_RATIO` (1.3×) the
  source's own nominal operator tracking, and no episode falls (a fall is worse than
  any tracking: the level's ratio is then infinite).

Run::

    python -m experiments.studies.seed_gate RUN [RUN ...] [--episodes N] [--jobs N]

A RUN is a run directory, a baseline (``lqg-track``) or a shipped agent (all its seeds).
It prints one row per source and PASS/FAIL with the criteria failed; exit status 0 when
every source passes, 3 when one fails (2: a usage error, 1: a runtime failure).
``--episodes`` cuts every scenario to N episodes (a quick look; the gate's verdict is
that of the scenarios' own counts, 20-100).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "MAX_MC_FALL_RATE",
    "MAX_SWEEP_RATIO",
    "MIN_NAVIGATED",
    "NOMINAL",
    "SCENARIOS",
    "SeedVerdict",
    "format_table",
    "gate",
    "main",
    "scenarios",
]

#: the scenario names the gate plays (``furuta evaluate``'s resolution of these names)
SCENARIOS = ("quick", "delay")
#: the nominal scenarios where no episode may fall
NOMINAL = ("hold", "pulses", "operator")
MONTECARLO = "montecarlo"
#: most Monte Carlo episodes that may fall, a fraction
MAX_MC_FALL_RATE = 0.01
#: fewest nominal operator episodes navigated, a fraction
MIN_NAVIGATED = 0.9
#: largest RMS tracking on a sweep level, as a multiple of the nominal operator tracking
MAX_SWEEP_RATIO = 1.3


def scenarios() -> list[Any]:
    """The scenarios of :data:`SCENARIOS`, in order."""
    from experiments.protocol.scenarios import resolve_scenarios

    return resolve_scenarios(SCENARIOS)


@dataclass(frozen=True)
class SeedVerdict:
    """The gate's criteria for one source (a training seed).

    Attributes
    ----------
    policy, source : str
        The policy's label and the source (run directory or baseline name).
    train_seed : int or None
    falls : dict of str -> (int, int)
        Falls and episodes of each nominal scenario.
    mc_falls : (int, int)
        Falls and episodes of the Monte Carlo scenario.
    navigated : float
        Fraction of the nominal operator episodes navigated.
    tracking : float
        Mean RMS tracking of the nominal operator episodes that survived, deg.
    torque : float
        Their mean RMS torque, N·m (reported, not a criterion).
    mc_navigated : float
        Fraction of the Monte Carlo episodes navigated (reported, not a criterion).
    sweep_ratio : float
        The worst sweep level's mean RMS tracking over ``tracking`` (inf where it falls).
    sweep_worst : str
        That level's scenario name.
    sweep_falls : int
        Episodes fallen over all the sweep levels.
    sweeps : dict of str -> float
        Every sweep level's ratio (inf where an episode fell).
    """

    policy: str
    source: str
    train_seed: int | None
    falls: dict[str, tuple[int, int]]
    mc_falls: tuple[int, int]
    navigated: float
    tracking: float
    torque: float
    mc_navigated: float
    sweep_ratio: float
    sweep_worst: str
    sweep_falls: int
    sweeps: dict[str, float]

    @property
    def failures(self) -> list[str]:
        """The criteria failed (empty: PASS)."""
        out = []
        if any(f for f, _ in self.falls.values()):
            out.append("nominal fall")
        falls, n = self.mc_falls
        if not n or falls > MAX_MC_FALL_RATE * n:
            out.append("MC falls")
        if not self.navigated >= MIN_NAVIGATED:  # (NaN fails)
            out.append("navigated")
        if not self.sweep_ratio <= MAX_SWEEP_RATIO:
            out.append("sweeps")
        return out

    @property
    def passed(self) -> bool:
        """Whether every criterion holds."""
        return not self.failures

    def to_json(self) -> dict[str, Any]:
        """The verdict as JSON values (inf and NaN as None)."""

        def number(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "policy": self.policy,
            "source": self.source,
            "train_seed": self.train_seed,
            "falls": {k: list(v) for k, v in self.falls.items()},
            "mc_falls": list(self.mc_falls),
            "navigated": number(self.navigated),
            "tracking": number(self.tracking),
            "torque": number(self.torque),
            "mc_navigated": number(self.mc_navigated),
            "sweep_ratio": number(self.sweep_ratio),
            "sweep_worst": self.sweep_worst,
            "sweep_falls": self.sweep_falls,
            "sweeps": {k: number(v) for k, v in self.sweeps.items()},
            "passed": self.passed,
            "failures": self.failures,
        }


def _mean_survivors(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if finite.size else math.nan


def gate(sets: Sequence[Any], scenario_list: Sequence[Any]) -> list[SeedVerdict]:
    """The verdict of every source in ``sets`` (EpisodeSets of :func:`scenarios`).

    Parameters
    ----------
    sets : sequence of experiments.protocol.records.EpisodeSet
        One per source and scenario, as :func:`experiments.run.rollout.evaluate` returns.
    scenario_list : sequence of Scenario
        The scenarios played: the nominal ones, ``montecarlo`` and the sweep levels
        (every other one).

    Raises
    ------
    ValueError
        A source lacks one of the nominal or Monte Carlo scenarios.
    """
    sweep = [s.name for s in scenario_list if s.name not in (*NOMINAL, MONTECARLO)]
    by_source: dict[tuple[str, str], dict[str, Any]] = {}
    seeds: dict[tuple[str, str], int | None] = {}
    for es in sets:
        key = (es.policy, es.source)
        by_source.setdefault(key, {})[es.scenario] = es
        seeds[key] = es.train_seed
    out = []
    for key, played in by_source.items():
        missing = [n for n in (*NOMINAL, MONTECARLO) if n not in played]
        if missing:
            raise ValueError(f"{key[1]}: not played on {', '.join(missing)}")

        def fell(name: str, played: dict[str, Any] = played) -> tuple[int, int]:
            f = played[name].metrics["fell"]
            return int(np.count_nonzero(f > 0)), int(f.size)

        operator = played["operator"].metrics
        tracking = _mean_survivors(operator["rms_tracking"])
        worst, worst_name, sweep_falls = -math.inf, "", 0
        ratios: dict[str, float] = {}
        for name in sweep:
            if name not in played:
                continue
            falls, _ = fell(name)
            sweep_falls += falls
            level = _mean_survivors(played[name].metrics["rms_tracking"])
            ratio = math.inf if falls or not math.isfinite(level) else level / tracking
            ratios[name] = ratio
            if not ratio <= worst:
                worst, worst_name = ratio, name
        out.append(
            SeedVerdict(
                policy=key[0],
                source=key[1],
                train_seed=seeds[key],
                falls={n: fell(n) for n in NOMINAL},
                mc_falls=fell(MONTECARLO),
                navigated=float(np.mean(operator["navigated"])),
                tracking=tracking,
                torque=_mean_survivors(operator["rms_torque"]),
                mc_navigated=float(np.mean(played[MONTECARLO].metrics["navigated"])),
                sweep_ratio=worst if worst_name else math.nan,
                sweep_worst=worst_name,
                sweep_falls=sweep_falls,
                sweeps=ratios,
            )
        )
    return out


def format_table(verdicts: Sequence[SeedVerdict]) -> str:
    """A Markdown table of the verdicts, one row per source."""
    lines = [
        "| source | seed | falls: hold / pulses / operator | MC falls | navigated | "
        "tracking | torque | MC navigated | worst sweep (× nominal) | sweep falls | verdict |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for v in verdicts:
        falls = ", ".join(f"{f}/{n}" for f, n in v.falls.values())
        verdict = "PASS" if v.passed else "FAIL (" + ", ".join(v.failures) + ")"
        seed = "–" if v.train_seed is None else str(v.train_seed)
        lines.append(
            f"| {v.source} | {seed} | {falls} | {v.mc_falls[0]}/{v.mc_falls[1]} | "
            f"{v.navigated:.2f} | {v.tracking:.1f}° | {v.torque:.4f} N·m | {v.mc_navigated:.2f} | "
            f"{v.sweep_ratio:.3f} ({v.sweep_worst}) | "
            f"{v.sweep_falls} | {verdict} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m experiments.studies.seed_gate``; returns the exit status."""
    from furuta_gym.determinism import KernelPinError, apply

    try:  # before anything imports torch, as the furuta command does: without the pins, the
        # agents played here (--jobs 1) ran other kernels than the pinned workers (--jobs 2)
        apply()
    except KernelPinError as exc:
        print(f"seed_gate: error: {exc}", file=sys.stderr)
        return 1
    from experiments.cli.evaluate import parse_policies
    from experiments.errors import UsageError
    from experiments.run.executors import add_executor_arguments, executor_from_args
    from experiments.run.rollout import evaluate

    parser = argparse.ArgumentParser(
        prog="python -m experiments.studies.seed_gate", description=__doc__.splitlines()[0]
    )
    parser.add_argument("policy", nargs="+", metavar="RUN", help="run directories or baselines")
    parser.add_argument(
        "--episodes", type=int, default=None, help="episodes per scenario (default: their own)"
    )
    parser.add_argument("--json", metavar="FILE", help="also write the verdicts as JSON")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_executor_arguments(parser)
    args = parser.parse_args(argv)
    try:
        if args.episodes is not None and args.episodes < 1:
            raise UsageError(f"--episodes must be at least 1, got {args.episodes}")
        specs = parse_policies(args.policy)
        chosen = scenarios()
        with executor_from_args(args) as executor:
            sets = evaluate(
                specs, chosen, args.episodes, progress=not args.no_progress, executor=executor
            )
    except UsageError as exc:
        print(f"seed_gate: error: {exc}", file=sys.stderr)
        return 2
    verdicts = gate(sets, chosen)
    print(format_table(verdicts))
    if args.json:
        from furuta_gym.runinfo import atomic_write_json

        atomic_write_json(args.json, [v.to_json() for v in verdicts])
    return 0 if all(v.passed for v in verdicts) else 3


if __name__ == "__main__":
    raise SystemExit(main())
