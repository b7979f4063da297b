"""The linear certificate of a policy in the loop the env runs, checked against simulation.

The plant is linearized at upright and discretized exactly (zero-order hold) at the
control period, with the encoders' measurement delay, the velocity filter's dynamics and the
controller's own states (the observer of (16)); a trained run is linearized at the upright
observation by torch autograd through its normalization and action scaling. Quantization,
noise, the torque limit and parameter ranges are left out (baselines.loop).

Prints (or, with --json, writes to stdout as one JSON object):
  stable, spectral_radius   the discrete closed loop (the free disk angle factored out)
  poles                     its eigenvalues, [re, im] in the z-plane
  hinf_norm                 ‖T_zω‖∞ from the magnets' ω = [w, ẇ] to the paper's z (11)
  gain_margin_db, phase_margin_deg, disk_margin   at the plant input
  delay_margin_steps        whole steps of extra measurement delay that destabilize
  delay_margin_s            extra loop delay tolerated, s (frequency response)
  equilibrium_torque        the policy's torque at upright, zero command (N·m)
  command_response          a policy that uses the command (lqg-track): the loop from a held
                            command c = 1 to the disk velocity (DC gain rad/s, step response)
--roa N also samples the region of attraction of the nonlinear env on an N×N grid of
initial (θ2, θ̇2), 5 s each (recovered = |θ2| < 0.1° over the last second).

Exit status: 0 when the certificate was computed (stable or not: read `stable`), 1 when
the policy cannot be certified (an observation layout it does not model, or a run trained
on FurutaSwingUp-v0), 2 bad arguments. --policy swingup is certified as its catch
controller, which it is near upright.

Examples:
  furuta certify --policy hinf --json
  furuta certify --policy lqr --env-kwargs measurement_delay=2
  furuta certify --policy runs/ppo-FurutaHold-v0-seed0 --roa 21 --roa-plot roa.png
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from experiments.cli.common import add_env_arguments, check_out_file, make_env, parse_env_kwargs

HELP = "the linear certificate of a policy (stability, H∞ norm, margins, delay margin, ROA)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta certify`` to ``parser``."""
    from experiments.run.policies import BASELINES

    parser.add_argument(
        "--policy",
        required=True,
        help=f"a baseline ({', '.join(BASELINES)}) or a trained run's directory",
    )
    add_env_arguments(parser, default_env="FurutaHold-v0")
    parser.add_argument(
        "--json", action="store_true", help="write the certificate to stdout as one JSON object"
    )
    parser.add_argument(
        "--roa",
        type=int,
        metavar="N",
        default=0,
        help="also sample the region of attraction on an N×N grid of initial θ2 in ±15° and "
        "θ̇2 in ±60°/s (nonlinear env, 5 s each; 0 = skip, the default; at most 201)",
    )
    parser.add_argument("--roa-plot", metavar="FILE.png", help="save the ROA map (with --roa)")


def run(args: argparse.Namespace) -> int:
    """Run ``furuta certify`` with the parsed ``args``; return the exit status."""
    import functools

    from agents.linearize import LayoutError
    from experiments.certify.certificates import certify_policy
    from experiments.certify.roa import MAX_ROA_GRID
    from experiments.errors import UsageError
    from experiments.run.policies import default_env, make_policy
    from furuta_gym.runinfo import provenance

    if args.roa < 0 or args.roa == 1 or args.roa > MAX_ROA_GRID:
        raise UsageError(
            f"--roa must be 0 (skip) or a grid size from 2 to {MAX_ROA_GRID}, got {args.roa}"
        )
    if args.roa_plot and not args.roa:
        raise UsageError("--roa-plot needs --roa N")
    check_out_file(args.roa_plot, "--roa-plot")
    env_kwargs = parse_env_kwargs(args.env_kwargs)
    trained_on, why = default_env([args.policy])
    if why is not None and trained_on == "FurutaSwingUp-v0":
        print(
            f"furuta certify: cannot certify {args.policy}: it trained on FurutaSwingUp-v0, "
            "whose observation (7 values, with sin θ2 and cos θ2) the linear model of the "
            "loop does not cover",
            file=sys.stderr,
        )
        return 1
    env = make_env(args.env, env_kwargs)
    try:
        policy = make_policy(args.policy, env)
        cert = certify_policy(args.policy, env, policy)
    except LayoutError as exc:
        print(f"furuta certify: cannot certify {args.policy}: {exc}")
        return 1
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    finally:
        env.close()
    out = {"env": args.env, "env_kwargs": env_kwargs, **cert.as_dict()}
    if args.roa:
        from experiments.certify.roa import region_of_attraction

        options = {"task": env.unwrapped.config.task, **env_kwargs}
        roa = region_of_attraction(
            functools.partial(make_policy, args.policy), env_options=options, n=args.roa
        )
        out["roa_fraction"] = roa.fraction
        out["roa"] = roa.as_dict()
        if args.roa_plot:
            from experiments.report.plots import plot_roa

            plot_roa({args.policy: roa}, args.roa_plot)
    if args.json:
        out["provenance"] = provenance()
        print(json.dumps(out, indent=2, allow_nan=False))
        return 0
    _print(out)
    if args.roa_plot:
        print(f"wrote {args.roa_plot}")
    return 0


def _fmt(value, unit: str = "", digits: int = 4) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}g}{unit}" if math.isfinite(value) else "inf"
    return f"{value}{unit}"


def _print(c: dict) -> None:
    print(f"policy {c['policy']} on {c['env']} {c['env_kwargs'] or ''}".rstrip())
    print(f"  control period {c['dt']} s, measurement delay {c['delay']} steps, ", end="")
    print(f"controller order {c['order']}")
    verdict = "STABLE" if c["stable"] else "UNSTABLE"
    print(f"  {verdict}: spectral radius {c['spectral_radius']:.5f}")
    by_delay = ", ".join(f"{r:.4f}" for r in c["spectral_radius_by_delay"])
    print(f"  spectral radius at 0, 1, 2, ... steps of delay: {by_delay}")
    print(f"  ‖T_zω‖∞            {_fmt(c['hinf_norm'])}")
    print(
        f"  gain margin        {_fmt(c['gain_margin_db'], ' dB')} "
        f"(up {_fmt(c['gain_margin_up_db'])}, down {_fmt(c['gain_margin_down_db'])} dB)"
    )
    print(f"  phase margin       {_fmt(c['phase_margin_deg'], '°')}")
    print(f"  disk margin α      {_fmt(c['disk_margin'])}")
    print(f"  delay margin       {_fmt(c['delay_margin_steps'], ' steps')}, ", end="")
    print(f"{_fmt(c['delay_margin_s'] and 1e3 * c['delay_margin_s'], ' ms')}")
    print(f"  equilibrium torque {_fmt(c['equilibrium_torque'], ' N·m')}")
    cr = c.get("command_response")
    if cr:
        print(
            f"  command → θ̇1      DC gain {_fmt(cr['dc_gain'], ' rad/s')} per unit command, "
            f"rise {_fmt(cr['rise_time_s'], ' s')}, overshoot {100 * cr['overshoot']:.1f} %, "
            f"settles (5 %) in {_fmt(cr['settling_time_s'], ' s')}, "
            f"peak |θ2| {math.degrees(cr['peak_theta2']):.3f}°"
        )
    if "roa_fraction" in c:
        print(f"  region of attraction (sampled): {c['roa_fraction']:.3f} of the grid")
    poles = ", ".join(f"{re:.4f}{im:+.4f}j" if im else f"{re:.4f}" for re, im in c["poles"][:6])
    print(f"  largest poles (z): {poles}{' …' if len(c['poles']) > 6 else ''}")
    for note in c["notes"]:
        print(f"  note: {note}")
