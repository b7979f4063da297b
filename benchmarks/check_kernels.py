"""``make check-kernels``: the numerics on every OpenBLAS kernel this CPU can run.

A developer check, not part of ``make test`` or CI. For each kernel (Haswell, Zen and
Sandybridge always; SkylakeX where ``/proc/cpuinfo`` lists ``avx512f``) it runs, in
subprocesses whose environment alone sets ``OPENBLAS_CORETYPE``:

1. the numerical tests: ``tests/baselines`` and the certificate tests
   (``tests/experiments/cli/test_certify.py``, ``cli/test_design.py``,
   ``cli/test_reproduce.py``);
2. ``furuta reproduce --out …`` (the paper's claims);
3. ``python -m benchmarks.check_kernels --dump FILE``, which writes every design's γ and
   gain (or controller realization) as JSON, and every baseline policy as built for its env
   (``make_policy``'s ``cls.for_env``): the matrices it runs and its actions on a fixed
   batch of observations (:func:`dump_policies`).

It then prints one table of the runs and one of the designs, and exits 1 if any run failed,
if any design's γ, gain or claim value differs between two kernels by more than
:data:`RTOL` relative (norm-wise: ``max|a − b| / max(max|a|, max|b|)``, see
:func:`relative_difference`), or if any built policy's matrix or action differs at all
(rows named ``policy …``, :data:`EXACT_PREFIX`: the policies run the committed designs of
:mod:`baselines.designs` and row-wise products, so their bits must not depend on the
kernel). Where the machine already sets ``OPENBLAS_CORETYPE`` or
``OPENBLAS_L2_SIZE`` (some processors need them), they are left alone and the check says so;
with ``OPENBLAS_CORETYPE`` set it runs once, on that kernel. Each run also asks OpenBLAS
which core it loaded (``OPENBLAS_VERBOSE=2``): Zen, for example, runs the Haswell kernels.

Usage::

    python -m benchmarks.check_kernels              # all kernels (minutes)
    python -m benchmarks.check_kernels --kernel Haswell --kernel Sandybridge
    python -m benchmarks.check_kernels --dump designs.json   # one process, no subprocess
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "EXACT_PREFIX",
    "RTOL",
    "compare",
    "dump_designs",
    "dump_policies",
    "kernels_for",
    "main",
    "preset_variables",
    "relative_difference",
]

#: Largest relative difference of a γ, a gain or a claim value between two kernels.
RTOL = 1e-6

#: Designs (dump entries) whose name starts with this must be equal bit for bit across kernels.
EXACT_PREFIX = "policy "

#: Kernels checked on every x86-64 CPU; SkylakeX is added where AVX-512 exists.
BASE_KERNELS = ("Haswell", "Zen", "Sandybridge")

#: The variables that choose or tune OpenBLAS's kernel; never changed where already set.
OPENBLAS_VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")

#: The numerical tests rerun per kernel.
TESTS = (
    "tests/baselines",
    "tests/experiments/cli/test_certify.py",
    "tests/experiments/cli/test_design.py",
    "tests/experiments/cli/test_reproduce.py",
)

#: OPENBLAS_CORETYPE values of a DYNAMIC_ARCH x86-64 OpenBLAS that ``--kernel`` accepts.
KNOWN_KERNELS = (
    "Prescott",
    "Core2",
    "Penryn",
    "Dunnington",
    "Nehalem",
    "Sandybridge",
    "Haswell",
    "SkylakeX",
    "CooperLake",
    "SapphireRapids",
    "Atom",
    "Barcelona",
    "Bobcat",
    "Bulldozer",
    "Piledriver",
    "Steamroller",
    "Excavator",
    "Zen",
)

ROOT = Path(__file__).resolve().parent.parent


def kernels_for(cpuinfo: str) -> list[str]:
    """The kernels to check on a CPU whose ``/proc/cpuinfo`` text is ``cpuinfo``.

    Parameters
    ----------
    cpuinfo : str
        The text of ``/proc/cpuinfo`` ("" where there is none).

    Returns
    -------
    list of str
        :data:`BASE_KERNELS`, plus ``"SkylakeX"`` if a ``flags`` line lists ``avx512f``.
    """
    avx512 = any(
        line.startswith("flags") and "avx512f" in line.split(":", 1)[-1].split()
        for line in cpuinfo.splitlines()
    )
    return [*BASE_KERNELS, *(["SkylakeX"] if avx512 else [])]


def preset_variables(environ: Mapping[str, str]) -> dict[str, str]:
    """The OpenBLAS variables (:data:`OPENBLAS_VARIABLES`) the environment already sets."""
    return {k: environ[k] for k in OPENBLAS_VARIABLES if environ.get(k, "") != ""}


def relative_difference(a: Any, b: Any) -> float:
    """Norm-wise relative difference of two numbers or (nested) arrays.

    ``max|a − b| / max(max|a|, max|b|)``; 0 when both are zero; ``inf`` when the shapes
    differ, one is None and the other not, or either holds a NaN.

    Parameters
    ----------
    a, b : float, array_like or None
        The two values.

    Returns
    -------
    float
        The relative difference (≥ 0).
    """
    from baselines.designs import relative_difference as arrays_difference

    if a is None or b is None:
        return 0.0 if a is None and b is None else math.inf
    return arrays_difference(a, b)


def _flatten(design: Mapping[str, Any]) -> dict[str, Any]:
    """``{"gamma": g, "K": {"Ac": …}}`` → ``{"gamma": g, "K.Ac": …}``."""
    out: dict[str, Any] = {}
    for key, value in design.items():
        if isinstance(value, Mapping):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def compare(
    dumps: Mapping[str, Mapping[str, Mapping[str, Any]]], rtol: float = RTOL
) -> list[dict[str, Any]]:
    """Compare the designs dumped by each kernel.

    Parameters
    ----------
    dumps : mapping
        ``{kernel: {design: {quantity: value or {name: array}}}}``, as written by
        :func:`dump_designs` (one entry per kernel).
    rtol : float
        The largest accepted :func:`relative_difference`; 0 (exact) for the designs named
        with :data:`EXACT_PREFIX`.

    Returns
    -------
    list of dict
        One row per design and quantity: ``design``, ``quantity``, ``max_rel`` (the largest
        difference between any kernel and the first), ``worst`` (that kernel), ``rtol`` (the
        tolerance applied) and ``ok``.
        A design or quantity missing from one kernel's dump is a row with ``max_rel = inf``.
    """
    kernels = list(dumps)
    if not kernels:
        return []
    ref_kernel = kernels[0]
    designs: dict[str, None] = {}
    for k in kernels:
        designs.update(dict.fromkeys(dumps[k]))
    rows = []
    for name in designs:
        flat = {k: _flatten(dumps[k][name]) if name in dumps[k] else None for k in kernels}
        quantities: dict[str, None] = {}
        for f in flat.values():
            quantities.update(dict.fromkeys(f or {}))
        for q in quantities:
            worst, max_rel = ref_kernel, 0.0
            ref = flat[ref_kernel]
            for k in kernels[1:]:
                other = flat[k]
                if ref is None or other is None or q not in ref or q not in other:
                    d = math.inf
                else:
                    d = relative_difference(ref[q], other[q])
                if d > max_rel or (math.isinf(d) and not math.isinf(max_rel)):
                    worst, max_rel = k, d
            if len(kernels) == 1 and (ref is None or q not in ref):
                max_rel = math.inf
            tol = 0.0 if name.startswith(EXACT_PREFIX) else rtol
            rows.append(
                {
                    "design": name,
                    "quantity": q,
                    "max_rel": max_rel,
                    "worst": worst,
                    "rtol": tol,
                    "ok": max_rel <= tol,
                }
            )
    return rows


# ------------------------------------------------------------------------------ designs
def dump_designs() -> dict[str, dict[str, Any]]:
    """Every design's γ and gain (static K, or the controller realization), as computed by
    the code the policies and ``furuta design`` / ``furuta reproduce`` run (the fresh
    computations: the policies' committed bits are :func:`dump_policies`')."""
    import numpy as np

    from baselines.hinf import certify, synthesize, synthesize_brl
    from baselines.hinf_delay import HInfDelayController
    from baselines.hinf_pole import HInfPoleController
    from baselines.lqg import lqg_design
    from baselines.lqr import lqr_gain
    from baselines.paper import PAPER_C1, PAPER_D12, PAPER_GAMMA, PAPER_K
    from baselines.swingup import CATCH_LQG_DESIGN as catch
    from furuta_gym.linear import published_model

    A, B1, B2 = published_model()
    plant = (A, B1, B2, PAPER_C1, PAPER_D12)

    def static(gamma: float | None, K: Any) -> dict[str, Any]:
        return {"gamma": gamma, "K": np.asarray(K, dtype=float).tolist()}

    def realization(gamma: float | None, c: Any) -> dict[str, Any]:
        mats = {m: np.asarray(getattr(c, m), dtype=float).tolist() for m in ("Ac", "Bc", "Cc")}
        return {"gamma": gamma, "K": {**mats, "Dc": np.asarray(c.Dc, dtype=float).tolist()}}

    paper = certify(*plant, PAPER_K, PAPER_GAMMA)
    thm1 = synthesize(*plant)
    fixed = synthesize(*plant, gamma=PAPER_GAMMA)
    brl = synthesize_brl(*plant, backoff=0.02)
    pole = HInfPoleController().synthesis
    delay = HInfDelayController().synthesis
    return {
        "hinf (the paper's K, its ‖T_zω‖∞)": static(paper.hinf_norm, PAPER_K),
        "theorem1, γ minimized (reproduce, design)": static(thm1.gamma, thm1.K),
        "theorem1 at γ = 4.9139": static(fixed.gamma, fixed.K),
        "brl, backoff 0.02 (design --lmi brl)": static(brl.gamma, brl.K),
        "hinf-pole": static(pole.gamma, pole.K),
        "hinf-delay": realization(delay.gamma, delay.controller),
        "lqr": static(None, lqr_gain(A, B2)),
        # the computations, not the committed bits LQGController and CatchLQG run
        "lqg": realization(None, lqg_design(0.01)),
        "lqg-catch (swingup's catch)": realization(
            None,
            lqg_design(
                0.01,
                delay=int(catch["delay"]),
                w_std=catch["w_std"],
                torque_std=catch["torque_std"],
            ),
        ),
    }


#: The baseline policies of ``make_policy`` (experiments.run.policies.BASELINES, which
#: benchmarks may not import) and their env: (name, controller class path, swing-up env).
POLICIES = (
    ("hinf", "baselines.controllers:HInfObserverController", False),
    ("hinf-ideal", "baselines.controllers:HInfStateFeedback", False),
    ("lqr", "baselines.controllers:LQRController", False),
    ("lqg", "baselines.lqg:LQGController", False),
    ("lqg-track", "baselines.lqg_track:LQGTrackController", False),
    ("hinf-pole", "baselines.hinf_pole:HInfPoleController", False),
    ("hinf-delay", "baselines.hinf_delay:HInfDelayController", False),
    ("swingup", "baselines.swingup:SwingUpController", True),
)


def dump_policies(steps: int = 40, rows: int = 4) -> dict[str, dict[str, Any]]:
    """Every baseline policy as built for its env: the matrices it runs and its actions.

    Per policy (keys ``policy <name>``): its ``discrete_realization()`` (Ac, Bc, Cc, Dc),
    the start map of a state-space controller (``rest``), the command path of ``lqg-track``
    (Bcmd, Dcmd), and ``actions``: ``predict`` on ``steps`` batches of ``rows`` observations
    drawn from a fixed seed (θ2 up to ±0.6 rad, so the swing-up both pumps and catches).
    """
    import importlib

    import numpy as np

    from baselines.controllers import StateSpaceController
    from furuta_gym.envs import FurutaEnv, FurutaSwingUpEnv

    rng = np.random.default_rng(20261218)
    obs = rng.uniform(-1.0, 1.0, size=(steps, rows, 5)) * [0.5, 0.6, 2.0, 4.0, 1.0]
    out: dict[str, dict[str, Any]] = {}
    for name, path, swingup in POLICIES:
        module, cls_name = path.split(":")
        cls = getattr(importlib.import_module(module), cls_name)
        env = FurutaSwingUpEnv() if swingup else FurutaEnv()
        policy = cls.for_env(env)
        env.close()
        r = policy.discrete_realization()
        mats = {m: np.asarray(getattr(r, m), dtype=float).tolist() for m in ("Ac", "Bc", "Cc")}
        mats["Dc"] = np.asarray(r.Dc, dtype=float).tolist()
        if isinstance(policy, StateSpaceController):
            mats["rest"] = np.asarray(policy._rest, dtype=float).tolist()
        if hasattr(policy, "command_path"):
            cp = policy.command_path()
            mats["Bcmd"] = np.asarray(cp.Bcmd, dtype=float).tolist()
            mats["Dcmd"] = np.asarray(cp.Dcmd, dtype=float).tolist()
        actions = [policy.predict(o)[0].astype(float).tolist() for o in obs]
        out[f"{EXACT_PREFIX}{name}"] = {"matrices": mats, "actions": actions}
    return out


# ------------------------------------------------------------------------------ runs
def _core(env: Mapping[str, str]) -> str:
    """The core OpenBLAS reports loading under ``env`` (``OPENBLAS_VERBOSE=2``)."""
    probe = subprocess.run(
        [sys.executable, "-c", "import numpy, scipy.linalg"],
        env={**env, "OPENBLAS_VERBOSE": "2"},
        capture_output=True,
        text=True,
        check=False,
    )
    cores = sorted(
        {
            line.split(":", 1)[1].strip()
            for line in (probe.stdout + probe.stderr).splitlines()
            if line.startswith("Core:")
        }
    )
    return "/".join(cores) or "?"


def _run(argv: Sequence[str], env: Mapping[str, str], log: Path) -> tuple[bool, float]:
    start = time.perf_counter()
    with log.open("a") as fh:
        fh.write(f"$ {' '.join(argv)}\n")
        fh.flush()
        proc = subprocess.run(
            list(argv), env=dict(env), cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT, check=False
        )
    return proc.returncode == 0, time.perf_counter() - start


def _claims(path: Path) -> dict[str, Any]:
    doc = json.loads(path.read_text())
    return {c["name"]: c["value"] for c in doc["claims"]}


def check(kernels: Sequence[str], workdir: Path) -> int:
    """Run every kernel, print the tables; 0 if all pass and agree, else 1."""
    preset = preset_variables(os.environ)
    for name, value in preset.items():
        print(f"check-kernels: {name}={value} is set by this machine; left alone")
    if "OPENBLAS_CORETYPE" in preset:
        kernels = [f"{preset['OPENBLAS_CORETYPE']} (preset)"]
        print("check-kernels: one run, on the preset kernel; nothing to compare between kernels")
    py = sys.executable
    runs, dumps = [], {}
    for kernel in kernels:
        env = dict(os.environ)
        if "OPENBLAS_CORETYPE" not in preset:
            env["OPENBLAS_CORETYPE"] = kernel  # this subprocess only
        log = workdir / f"{kernel.split()[0]}.log"
        dump, claims = (
            workdir / f"{kernel.split()[0]}.json",
            workdir / f"{kernel.split()[0]}-r.json",
        )
        core = _core(env)
        print(f"check-kernels: {kernel} (OpenBLAS core {core}) ...", flush=True)
        tests_ok, t_tests = _run(
            [py, "-m", "pytest", "-q", "-p", "no:cacheprovider", *TESTS], env, log
        )
        repro_ok, t_repro = _run(
            [py, "-m", "experiments.cli", "reproduce", "--out", str(claims)], env, log
        )
        dump_ok, t_dump = _run(
            [py, "-m", "benchmarks.check_kernels", "--dump", str(dump)], env, log
        )
        if dump_ok:
            dumps[kernel] = json.loads(dump.read_text())
            if claims.exists():
                dumps[kernel]["furuta reproduce (claim values)"] = _claims(claims)
        runs.append((kernel, core, tests_ok, repro_ok, dump_ok, t_tests + t_repro + t_dump, log))
    print()
    print("| kernel | OpenBLAS core | tests | reproduce | designs | time (s) |")
    print("|---|---|---|---|---|---|")
    for kernel, core, a, b, c, t, _ in runs:
        verdict = ["pass" if ok else "FAIL" for ok in (a, b, c)]
        print(f"| {kernel} | {core} | {' | '.join(verdict)} | {t:.0f} |")
    rows = compare(dumps)
    print()
    print("| design | quantity | max relative difference | kernel | tolerance | within |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        mark = "yes" if r["ok"] else "NO"
        tol = "exact" if r["rtol"] == 0 else f"{r['rtol']:g}"
        print(
            f"| {r['design']} | {r['quantity']} | {r['max_rel']:.2e} | {r['worst']} | {tol} "
            f"| {mark} |"
        )
    failed_runs = [(k, log) for k, _, a, b, c, _, log in runs if not (a and b and c)]
    differing = [r for r in rows if not r["ok"]]
    print()
    for kernel, log in failed_runs:
        print(f"check-kernels: {kernel} failed; its log: {log} (kept with --keep DIR)")
    if differing:
        names = sorted({r["design"] for r in differing})
        print(f"check-kernels: {len(differing)} quantities differ beyond their tolerance: {names}")
    if failed_runs or differing or not dumps:
        print("check-kernels: FAILED")
        return 1
    print(
        f"check-kernels: {len(runs)} kernels pass; designs agree within {RTOL:g}, "
        "the built policies exactly"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.check_kernels", description=__doc__)
    parser.add_argument(
        "--kernel",
        action="append",
        help="an OPENBLAS_CORETYPE to check (repeatable; default: "
        "Haswell, Zen, Sandybridge, and SkylakeX with AVX-512)",
    )
    parser.add_argument("--dump", metavar="FILE.json", help="only write this process's designs")
    parser.add_argument("--keep", metavar="DIR", help="keep the logs and dumps in DIR")
    args = parser.parse_args(argv)
    if args.dump:
        from furuta_gym.runinfo import atomic_write_json

        atomic_write_json(args.dump, {**dump_designs(), **dump_policies()})
        return 0
    if args.kernel:
        unknown = [k for k in args.kernel if k not in KNOWN_KERNELS]
        if unknown:
            parser.error(f"unknown kernel(s) {unknown}; known: {', '.join(KNOWN_KERNELS)}")
        kernels = list(dict.fromkeys(args.kernel))
    else:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            cpuinfo = ""
        kernels = kernels_for(cpuinfo)
    start = time.perf_counter()
    if args.keep:
        workdir = Path(args.keep)
        workdir.mkdir(parents=True, exist_ok=True)
        rc = check(kernels, workdir)
    else:
        with tempfile.TemporaryDirectory(prefix="check-kernels-") as tmp:
            rc = check(kernels, Path(tmp))
    print(f"check-kernels: {time.perf_counter() - start:.0f} s")
    return rc


if __name__ == "__main__":
    sys.exit(main())
