"""Synthesize the H∞ state-feedback gain and certify it (section 4.2, Theorem 1).

Solves LMI (13) of Theorem 1 (``--lmi theorem1``) or the standard
bounded-real lemma (``--lmi brl``) with cvxpy and Clarabel, for the reduced
model (10) of the chosen parameters and the paper's C1 = [0.1 I3; 0],
D12 = [0 0 0 1]ᵀ. Prints K (u = K x, x = [θ̇1, θ2, θ̇2]), γ, the closed-loop
poles, the certified γ and the independently measured H∞ norm (Hamiltonian
bisection), and the solve time. ``--gamma`` checks feasibility at a given
level instead of minimizing it.

Exit status: 0 certified, 1 infeasible or not certified (the solver status is
named), 2 bad arguments.

Examples:
  furuta design                                   # the paper's matrices, Theorem 1
  furuta design --params table2 --lmi brl
  furuta design --gamma 4.9139 --out gain.json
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
        choices=("theorem1", "brl"),
        default="theorem1",
        help="LMI (13) of Theorem 1 (default) or the standard bounded-real lemma",
    )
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
    import numpy as np

    from baselines.hinf import (
        RICCATI_STATUS,
        SynthesisError,
        certify,
        synthesize,
        synthesize_brl,
    )
    from baselines.paper import PAPER_C1, PAPER_D12, PAPER_GAMMA, PAPER_K
    from experiments.cli import UsageError

    if args.gamma is not None and not (math.isfinite(args.gamma) and args.gamma > 0):
        raise UsageError(f"--gamma must be a positive number, got {args.gamma}")
    if args.backoff is not None:
        if not (math.isfinite(args.backoff) and args.backoff >= 0):
            raise UsageError(f"--backoff must be >= 0, got {args.backoff}")
        if args.gamma is not None:
            raise UsageError("--backoff applies only when γ is minimized (no --gamma)")
    backoff = args.backoff
    if backoff is None and args.gamma is None and args.lmi == "brl":
        backoff = 0.02
    A, B1, B2 = design_model(args.params)
    solve = synthesize if args.lmi == "theorem1" else synthesize_brl
    print(f"design model: {args.params}; LMI: {args.lmi}; solver: Clarabel")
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
    print(f"LMI solve    = status {result.status} at γ = {result.gamma:.5f}")
    print(f"γ certified  = {result.gamma:.5f}   (paper: {PAPER_GAMMA}, K = {PAPER_K.ravel()})")
    print(f"‖T_zω‖∞      = {result.hinf_norm:.5f}   (measured independently, Hamiltonian)")
    poles = ", ".join(
        f"{p.real:.3f}{p.imag:+.3f}j" if p.imag else f"{p.real:.3f}"
        for p in result.closed_loop_poles
    )
    print(f"poles        = {poles}   (1/s)")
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
