"""Synthesize the H∞ state-feedback gain and certify it (section 4.2, Theorem 1).

Solves LMI (13) of Theorem 1 (``--lmi theorem1``) or the standard
bounded-real lemma (``--lmi brl``; backed off from its infimum, the default, the gain is
the Riccati equation's central gain instead, unique) with cvxpy and Clarabel, for the reduced
model (10) of the chosen parameters and the paper's C1 = [0.1 I3; 0],
D12 = [0 0 0 1]ᵀ. Prints K (u = K x, x = [θ̇1, θ2, θ̇2]), γ, the closed-loop
poles, the certified γ and the independently measured H∞ norm (Hamiltonian
bisection), and the solve time. ``--gamma`` checks feasibility at a given
level instead of minimizing it.

``--lmi dstab`` adds a D-stability region (``--alpha``, ``--radius``, ``--center``,
``--zeta``; baselines.hinf_pole); ``--lmi delay`` designs ``hinf-delay``, the discrete H∞
state feedback (Riccati) on a Kalman filter for a nominal measurement delay
(``--nominal-delay``), certified over ``--delays LO HI`` (baselines.hinf_delay). Both
print their certificate in the env's loop (furuta certify's figures: stability at 0-4
steps of delay, ‖T_zω‖∞, delay margin).

Exit status: 0 certified, 1 infeasible or not certified (the solver status is
named), 2 bad arguments.

Examples:
  furuta design                                   # the paper's matrices, Theorem 1
  furuta design --params table2 --lmi brl
  furuta design --gamma 4.9139 --out gain.json
  furuta design --lmi dstab --alpha 1 --radius 9.5 --zeta 0.7
  furuta design --lmi delay --nominal-delay 2 --delays 2 2
"""

from __future__ import annotations

import argparse
import math
import sys

HELP = "synthesize and certify the H∞ gain of Theorem 1 (or the bounded-real lemma)"

#: the design models; spelled like the env's params option (paper_fit), "-" accepted with a note
PARAMS = ("paper_matrices", "table2", "paper_fit")


def _params(text: str) -> str:
    """argparse type: one of PARAMS; a ``-`` spelling is accepted with a warning naming it."""
    import warnings

    from furuta_gym.config import params_name

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            name = params_name(text, PARAMS)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid choice: {text!r} (choose from {', '.join(PARAMS)})"
        ) from None
    for w in caught:
        print(f"furuta design: {w.message}", file=sys.stderr)
    return name


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta design`` to ``parser``."""
    parser.add_argument(
        "--params",
        type=_params,
        metavar="{" + ",".join(PARAMS) + "}",
        default="paper_matrices",
        help="design model: the matrices published in section 5.2 (paper_matrices, default), "
        "or the linear model of Table 2 as printed (table2, the env's default plant), or of "
        "FurutaParams.paper_fit() (paper_fit); spelled like the env's params option",
    )
    parser.add_argument(
        "--lmi",
        choices=("theorem1", "brl", "dstab", "delay"),
        default="theorem1",
        help="LMI (13) of Theorem 1 (default), the standard bounded-real lemma, the H∞ LMI "
        "with a D-stability region (hinf-pole), or the discrete H∞ state feedback on a "
        "Kalman filter for a measurement delay (hinf-delay); the last two design on the "
        "published matrices",
    )
    region = parser.add_argument_group("--lmi dstab: the pole region (defaults: hinf-pole's)")
    region.add_argument("--alpha", type=float, help="minimum decay rate, 1/s (default 1)")
    region.add_argument("--radius", type=float, help="disk radius, rad/s (default 9.5)")
    region.add_argument("--center", type=float, help="the disk is centred at −CENTER (0)")
    region.add_argument("--zeta", type=float, help="minimum damping ratio (default 0.7)")
    delay = parser.add_argument_group(
        "--lmi delay: the delays and weights (defaults: hinf-delay's, at its fixed γ; "
        "--rho backs off 50 % from its own γ_min instead)"
    )
    delay.add_argument(
        "--nominal-delay", type=int, help="the Kalman filter's design delay, control steps"
    )
    delay.add_argument(
        "--delays", type=int, nargs=2, metavar=("LO", "HI"), help="range to certify, steps"
    )
    delay.add_argument("--noise-std", type=float, help="the filter's reading-noise std, rad")
    delay.add_argument("--rho", type=float, help="torque weight in z")
    parser.add_argument(
        "--gamma",
        type=float,
        default=None,
        help="check feasibility at this H∞ level instead of minimizing γ",
    )
    parser.add_argument(
        "--backoff",
        type=float,
        default=None,
        help="after minimizing γ, certify at (1 + BACKOFF)·γ_min (default 0 for theorem1, "
        "0.02 for brl, whose infimum is reached only with an unbounded gain)",
    )
    parser.add_argument("--out", metavar="FILE.json", help="also write the result as JSON")


def design_model(params: str):
    """(A, B1, B2) of the chosen design model."""
    from furuta_gym.linear import published_model, reduced_model
    from furuta_gym.params import FurutaParams

    if params == "paper_matrices":
        return published_model()
    if params == "table2":
        return reduced_model(FurutaParams.table2())
    return reduced_model(FurutaParams.paper_fit())


def run(args: argparse.Namespace) -> int:
    """Run ``furuta design`` with the parsed ``args``; return the exit status."""
    from experiments.cli.common import check_out_file

    check_out_file(args.out, "--out")  # a FIFO, device or symlink: refused, before the work

    import numpy as np

    from baselines.hinf import (
        RICCATI_GAIN_STATUS,
        RICCATI_STATUS,
        SynthesisError,
        certify,
        synthesize,
        synthesize_brl,
    )
    from baselines.paper import PAPER_C1, PAPER_D12, PAPER_GAMMA, PAPER_K
    from experiments.errors import UsageError

    if args.gamma is not None and not (math.isfinite(args.gamma) and args.gamma > 0):
        raise UsageError(f"--gamma must be a positive number, got {args.gamma}")
    if args.backoff is not None:
        if not (math.isfinite(args.backoff) and args.backoff >= 0):
            raise UsageError(f"--backoff must be >= 0, got {args.backoff}")
        if args.gamma is not None:
            raise UsageError("--backoff applies only when γ is minimized (no --gamma)")
    if args.lmi in ("dstab", "delay"):
        return _run_future_work(args)
    backoff = args.backoff
    if backoff is None and args.gamma is None and args.lmi == "brl":
        backoff = 0.02
    A, B1, B2 = design_model(args.params)
    solve = synthesize if args.lmi == "theorem1" else synthesize_brl
    how = "none (Riccati gain)" if args.lmi == "brl" and backoff else "Clarabel"
    print(f"design model: {args.params}; LMI: {args.lmi}; solver: {how}")
    print(f"  A  = {np.array2string(A, precision=4, separator=', ')}".replace("\n", "\n       "))
    print(f"  B2 = {np.array2string(B2.ravel(), precision=4, separator=', ')}")
    try:
        result = solve(A, B1, B2, PAPER_C1, PAPER_D12, gamma=args.gamma, backoff=backoff or None)
    except SynthesisError as exc:
        print(f"furuta design: not certified: status {exc.status!r}: {exc}")
        return 1
    K = result.K.ravel()
    print(f"K = [{', '.join(f'{k:.4f}' for k in K)}]   (u = K·[θ̇1, θ2, θ̇2], N·m)")
    if result.gamma_min is not None:
        how = (
            "the exact infimum, by Riccati bisection: the LMI reaches it only as ‖K‖ → ∞"
            if result.phase1_status == RICCATI_STATUS
            else f"solver status {result.phase1_status}"
        )
        print(f"γ minimized  = {result.gamma_min:.5f} ({how})")
    if result.status == RICCATI_GAIN_STATUS:
        print(
            f"gain         = the Riccati equation's central gain at γ = {result.gamma:.5f} "
            "(unique; no LMI solve)"
        )
    else:
        print(f"LMI solve    = status {result.status} at γ = {result.gamma:.5f}")
    print(f"γ certified  = {result.gamma:.5f}   (paper: {PAPER_GAMMA}, K = {PAPER_K.ravel()})")
    print(f"‖T_zω‖∞      = {result.hinf_norm:.5f}   (measured independently, Hamiltonian)")
    poles = ", ".join(
        f"{p.real:.3f}{p.imag:+.3f}j" if p.imag else f"{p.real:.3f}"
        for p in result.closed_loop_poles
    )
    print(f"poles        = {poles}   (1/s)")
    if result.status == RICCATI_GAIN_STATUS:
        print(f"design time  = {result.solve_time:.3f} s")
    else:
        print(f"LMI max eig  = {result.lmi_max_eig:.3e}   solve time = {result.solve_time:.3f} s")
    paper = certify(A, B1, B2, PAPER_C1, PAPER_D12, PAPER_K)
    print(f"for comparison, the paper's K (15) on this model: ‖T_zω‖∞ = {paper.hinf_norm:.5f}")
    if args.out:
        from furuta_gym.runinfo import atomic_write_json, provenance

        path = atomic_write_json(
            args.out,
            {
                "params": args.params,
                "lmi": args.lmi,
                "K": result.K,
                "gamma": result.gamma,
                "gamma_min": result.gamma_min,
                "hinf_norm": result.hinf_norm,
                "closed_loop_poles": [[p.real, p.imag] for p in result.closed_loop_poles],
                "solve_time": result.solve_time,
                "status": result.status,
                "provenance": provenance(),
            },
        )
        print(f"wrote {path}")
    return 0


def delay_lines(result) -> list[str]:
    """What ``--lmi delay`` prints about a :class:`baselines.hinf_delay.DelayResult`.

    Two kinds of certificate, named apart: the state-feedback gain has ‖T_zω‖∞ < γ
    (measured by the Hamiltonian test); the output-feedback loop (Kalman filter and gain) is
    checked at each delay by its spectral radius and its measured ‖T_zω‖∞, not bounded by γ.
    """
    import numpy as np

    K = ", ".join(f"{k:.4f}" for k in np.asarray(result.K).ravel())
    lines = [
        f"H∞ state feedback (discrete Riccati): γ_min = {result.gamma_min:.5f} (bisection), "
        f"γ = {result.gamma:.5f}; K = [{K}]   (u = K·[θ̇1, θ2, θ̇2], N·m)",
        f"γ certified  = {result.gamma:.5f} for the gain; ‖T_zω‖∞ = {result.hinf_norm:.5f} "
        "(state feedback, measured independently)",
        f"Kalman filter for {result.nominal} steps; each delay, the output-feedback loop "
        "(spectral radius and ‖T_zω‖∞ by the Hamiltonian test):",
    ]
    for d, g in result.vertex_gamma.items():
        rho = result.vertex_radius[d]
        text = "unstable" if g is None else f"stable, ‖T_zω‖∞ = {g:.4f}"
        lines.append(f"  delay {d}: spectral radius {rho:.5f}, {text}")
    lines.append(f"stable with a finite ‖T_zω‖∞ at delays: {result.feasible_delays}")
    return lines


def _run_future_work(args: argparse.Namespace) -> int:
    """--lmi dstab / delay: design, certify, and print the loop certificate."""
    import dataclasses

    from baselines.hinf import SynthesisError
    from baselines.loop import certify_loop
    from experiments.errors import UsageError
    from furuta_gym.config import FurutaConfig

    if args.gamma is not None or args.backoff is not None or args.params != "paper_matrices":
        raise UsageError(f"--lmi {args.lmi} designs on the published matrices, γ minimized")
    config = FurutaConfig()
    try:
        if args.lmi == "dstab":
            from baselines.hinf_pole import (
                DEFAULT_REGION,
                POLE_BACKOFF,
                design_gamma,
                synthesize_pole,
            )

            changes = {
                k: getattr(args, k)
                for k in ("alpha", "radius", "center", "zeta")
                if getattr(args, k) is not None
            }
            region = dataclasses.replace(DEFAULT_REGION, **changes)
            print(f"H∞ LMI with the D-stability region {region.describe()}; solver: Clarabel")
            result, _ = synthesize_pole(region, gamma=design_gamma(region))
            K = result.K.ravel()
            print(f"K = [{', '.join(f'{k:.4f}' for k in K)}]   (u = K·[θ̇1, θ2, θ̇2], N·m)")
            if result.gamma_min is None:
                print("γ fixed      = hinf-pole's design level (the infimum is 2.520-2.525)")
            else:
                print(
                    f"γ minimized  = {result.gamma_min:.5f} (solver status "
                    f"{result.phase1_status}), backed off by {100 * POLE_BACKOFF:g} %"
                )
            print(f"γ certified  = {result.gamma:.5f}   ‖T_zω‖∞ = {result.hinf_norm:.5f}")
            poles = ", ".join(f"{p:.3f}" for p in result.closed_loop_poles)
            print(f"poles        = {poles}   (1/s, inside the region)")
            from baselines.loop import DiscreteController

            ctrl = DiscreteController.static([[0.0, K[1], K[0], K[2]]], config.dt, "hinf-pole")
        else:
            from baselines.hinf_delay import DEFAULT_DESIGN, synthesize_delay

            changes = {}
            if args.nominal_delay is not None:
                changes["nominal"] = args.nominal_delay
            if args.delays is not None:
                changes["delays"] = tuple(args.delays)
            if args.noise_std is not None:
                changes["noise_std"] = args.noise_std
            if args.rho is not None:
                changes["rho"] = args.rho
            # Other weights than the shipped ones back off from their own γ_min.
            design = (
                dataclasses.replace(DEFAULT_DESIGN, **changes, gamma=None)
                if "rho" in changes
                else dataclasses.replace(DEFAULT_DESIGN, **changes)
            )
            print(
                f"discrete H∞ state feedback and a Kalman filter for {design.nominal} steps of "
                f"delay, checked over {design.delays[0]}-{design.delays[1]} steps; no solver"
            )
            delay_result = synthesize_delay(design, dt=config.dt)
            for line in delay_lines(delay_result):
                print(line)
            ctrl = delay_result.controller
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    except SynthesisError as exc:
        print(f"furuta design: not certified: status {exc.status!r}: {exc}")
        return 1
    cert = certify_loop(config, ctrl)
    radii = ", ".join(f"{r:.4f}" for r in cert.spectral_radius_by_delay)
    print(f"in FurutaHold-v0's loop (Table 2 plant, 100 Hz, filter): stable {cert.stable}")
    print(f"  spectral radius at 0-4 steps of delay: {radii}")
    print(f"  delay margin {cert.delay_margin_steps} steps", end="")
    if cert.delay_margin_s is not None:
        print(f" ({1e3 * cert.delay_margin_s:.1f} ms)", end="")
    print(f"; ‖T_zω‖∞ = {cert.hinf_norm if cert.hinf_norm is None else round(cert.hinf_norm, 4)}")
    return 0
