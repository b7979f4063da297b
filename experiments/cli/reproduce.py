"""Reproduce the paper's experiment in simulation and check each of its claims.

Pujol-Vazquez et al. (2018), sections 4-5: the H∞ gain of Theorem 1 on the
published model, then the controller (16) on the pendulum while the MDC
coils play the pulse train of fig. 11, and the disturbance observer (17).
Claims checked (each printed with the measured value and its threshold):

1. LMI (13) on the published matrices gives a certified gain at γ ≤ 4.9139.
2. The paper's K = [0.1627, 4.5475, 0.7761] stabilizes the published model and
   its closed-loop ‖T_zω‖∞ (measured independently) is ≤ 4.9139.
3. Under the pulse train, with (16), the pendulum stays within 1° (fig. 8)
   and does not fall.
4. Each 2-s press moves the load disk by more than 25° in the pressed
   direction (figs. 9, 11), from the press to 1 s after its release (presses
   still held at the end of the episode are left out).
5. ŵ1 ≈ ŵ3 and both track w: pairwise correlations of w, ŵ1, ŵ3 ≥ 0.9 (fig. 12).
6. ŵ ≈ 0 (fig. 13): RMS ŵ below 10 % of the RMS of dw/dt, the value a
   kinematic perturbation θ2 + w would show.

The episode is the ``pulses`` scenario (FurutaNav-v0, commands="pulses",
initial tilt U(±0.005 rad), 100 Hz, 16000-count encoders) with seed --seed.
--env-kwargs changes the plant or sensors to see which claims survive.

Exit status: 0 if every claim holds, 1 if one fails, 2 on bad arguments.

--agent NAME [--seed K]: instead, retrain shipped agent NAME (every seed, or
training seed K) from the portable command its metadata.json records (recipe
file and entry, seed, full budget) in a temporary directory, with the
training's progress bar on a terminal, and compare the new policy.pt's SHA-256
with the shipped one. Prints "identical" (exit 0), or else the metric means of
both on the nominal scenarios (hold, pulses, operator; swingup for a swing-up
agent) and exits 1. An unknown name or seed exits 2 listing the shipped ones.
One seed of ppo-residual-lqr trains in about 2.2 min on an idle core (330 s
of CPU on an AMD EPYC). Training runs under the kernel pins (furuta_gym.determinism:
torch's default ATen kernels, MKL's compatible path), so "identical" is expected
on every x86-64 CPU.

Examples:
  furuta reproduce
  furuta reproduce --plot figs8-13.png --out reproduce.json
  furuta reproduce --env-kwargs measurement_delay=1
  furuta reproduce --agent ppo-residual-lqr --seed 0
"""

from __future__ import annotations

import argparse
import itertools
import math
from typing import Any

import numpy as np

from experiments.certify.claims import Claim, synthesis_claims
from experiments.cli.common import non_negative_int

HELP = "reproduce the paper's experiment in simulation and check its claims"

#: seconds after a release at which the disk displacement of a press is read
SETTLE = 1.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta reproduce`` to ``parser``."""
    parser.add_argument(
        "--seed",
        type=non_negative_int,
        default=None,
        help="episode seed, >= 0 (default: the pulses scenario's, 200000); with --agent, "
        "the training seed to retrain (default: every shipped seed)",
    )
    parser.add_argument(
        "--agent",
        metavar="NAME",
        help="retrain this shipped agent from its recorded command and check that policy.pt "
        "is identical (`furuta evaluate --list-policies` lists them)",
    )
    parser.add_argument(
        "--env-kwargs",
        nargs="*",
        metavar="KEY=VALUE",
        default=[],
        help="change env options of the pulses scenario (e.g. measurement_delay=1)",
    )
    parser.add_argument("--plot", metavar="FILE.png", help="save the figs. 8-13 time series")
    parser.add_argument("--out", metavar="FILE.json", help="write the claims as JSON")


def press_displacements(theta1: np.ndarray, command: np.ndarray, dt: float) -> list[tuple]:
    """Per complete press (a maximal run of one nonzero command that is released before
    the end): (sign, displacement in θ1's units).

    The displacement is θ1 ``SETTLE`` s after the release (or at the end)
    minus θ1 at the press's first step. A press still held when the episode
    ends is left out (the pulse train's last press is cut by the 20 s limit).
    """
    out = []
    edges = np.flatnonzero(np.diff(command) != 0) + 1
    bounds = [0, *edges.tolist(), len(command)]
    settle = round(SETTLE / dt)
    for start, stop in itertools.pairwise(bounds):
        c = command[start]
        if c == 0 or stop >= len(command):
            continue
        end = min(stop + settle, len(theta1) - 1)
        out.append((float(c), float(theta1[end] - theta1[start])))
    return out


def episode_claims(trace: Any, estimates: np.ndarray) -> list[Claim]:
    """Claims 3-6 on one pulse-train episode and its observer estimates (ŵ1, ŵ, ŵ3)."""
    theta1 = np.degrees(trace.state[:, 0])
    theta2 = np.degrees(trace.state[:, 2])
    claims = [
        Claim(
            "no_fall",
            "episode steps held (of the full length)",
            len(trace),
            f"= {trace.horizon}",
            not trace.terminated and len(trace) >= trace.horizon,
        ),
        Claim(
            "pendulum_under_1deg",
            "max |θ2| (deg)",
            float(np.max(np.abs(theta2))),
            "< 1°",
            float(np.max(np.abs(theta2))) < 1.0,
        ),
    ]
    presses = press_displacements(theta1, trace.command, trace.dt)
    signed = [c * d for c, d in presses]
    worst = min(signed) if signed else math.nan
    claims.append(
        Claim(
            "disk_over_25deg",
            f"smallest disk displacement of the {len(presses)} presses, pressed direction (deg)",
            worst,
            "> 25°",
            bool(signed) and worst > 25.0,
        )
    )
    w, w1, w_rate, w3 = trace.w, estimates[:, 0], estimates[:, 1], estimates[:, 2]

    def corr(a: np.ndarray, b: np.ndarray) -> float:
        if np.std(a) == 0 or np.std(b) == 0:
            return math.nan
        return float(np.corrcoef(a, b)[0, 1])

    for name, text, a, b in (
        ("w1_tracks_w", "corr(w, ŵ1)", w, w1),
        ("w3_tracks_w", "corr(w, ŵ3)", w, w3),
        ("w1_equals_w3", "corr(ŵ1, ŵ3)", w1, w3),
    ):
        value = corr(a, b)
        claims.append(Claim(name, text, value, "≥ 0.9", value >= 0.9))
    dw = np.diff(w) / trace.dt
    rms_rate = float(np.sqrt(np.mean(w_rate**2)))
    rms_dw = float(np.sqrt(np.mean(dw**2))) if dw.size else math.nan
    ratio = rms_rate / rms_dw if rms_dw > 0 else math.inf
    claims.append(Claim("w_rate_near_zero", "RMS ŵ / RMS dw/dt", ratio, "< 0.1", ratio < 0.1))
    return claims


def run(args: argparse.Namespace) -> int:
    """Run ``furuta reproduce`` with the parsed ``args``; return the exit status."""
    from experiments.cli.common import check_out_file

    check_out_file(args.out, "--out")  # a FIFO, device or symlink: refused, before the work

    import dataclasses

    from experiments.cli.common import parse_env_kwargs
    from experiments.errors import UsageError
    from experiments.protocol.scenarios import get_scenario
    from experiments.run.rollout import PolicySource, parse_policy, run_episodes

    if args.agent is not None:
        given = [
            f
            for f, v in (
                ("--env-kwargs", args.env_kwargs),
                ("--plot", args.plot),
                ("--out", args.out),
            )
            if v
        ]
        if given:
            raise UsageError(f"{', '.join(given)}: not with --agent (it retrains and compares)")
        from experiments.cli import reproduce_agent

        return reproduce_agent.run(args)
    base = get_scenario("pulses")
    extra = parse_env_kwargs(args.env_kwargs)
    scenario = dataclasses.replace(
        base,
        options={**base.options, **extra},
        seed=base.seed if args.seed is None else args.seed,
    )
    claims, record = synthesis_claims()
    try:
        episodes = run_episodes(
            PolicySource(parse_policy("hinf")).for_env, scenario, 1, keep=[0], estimates=True
        )
    except (TypeError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    trace, est = episodes.traces[0], episodes.estimates[0]
    print(
        f"episode: {scenario.env_id} {dict(scenario.options)} seed {scenario.seed}, "
        f"controller (16), {len(trace)} steps at {1 / trace.dt:g} Hz"
    )
    claims += episode_claims(trace, est)
    for claim in claims:
        print(claim.line())
    failed = [c.name for c in claims if not c.passed]
    print(
        "all claims hold" if not failed else f"{len(failed)} claim(s) failed: {', '.join(failed)}"
    )
    if args.plot:
        from experiments.report.plots import plot_trace

        path = plot_trace(
            {"hinf (16)": trace},
            args.plot,
            title="Pulse train with the paper's controller (figs. 8-13 in simulation)",
            estimates={"hinf (16)": est[:, [0, 2]]},
        )
        print(f"wrote {path}")
    if args.out:
        from experiments.protocol.scenarios import jsonable
        from furuta_gym.runinfo import atomic_write_json, provenance

        path = atomic_write_json(
            args.out,
            {
                "scenario": scenario.describe(),
                "synthesis": record,
                "claims": [dataclasses.asdict(c) for c in claims],
                "passed": not failed,
                "env_kwargs": jsonable(extra),
                "provenance": provenance(),
            },
        )
        print(f"wrote {path}")
    return 0 if not failed else 1
