"""Training is CPU-independent under the kernel pins: emulate other CPUs on this one.

    python -m benchmarks.train_determinism [--timesteps N] [--jobs J]

Trains the ppo-residual-lqr recipe (``furuta train --algo ppo --env FurutaNav-v0
--residual lqr --seed 0``) for a few steps (default 4096) once per case, each in
its own process whose environment alone differs, and compares the SHA-256 of
the ``policy.pt`` written. With the pins (:mod:`furuta_gym.determinism`) each
case emulates another CPU through the libraries' own dispatch switches:

* ``MKL_ENABLE_INSTRUCTIONS`` = SSE4_2, AVX, AVX2: MKL's code paths of older CPUs;
* ``NPY_DISABLE_CPU_FEATURES``: numpy without its dispatched AVX2/AVX-512 loops
  (an x86-64-v2 CPU);
* ``NUMBA_CPU_NAME=generic``: the simulator compiled for a generic x86-64;
* ``OPENBLAS_CORETYPE`` = Haswell, Sandybridge: OpenBLAS's kernels (skipped
  where the machine already sets ``OPENBLAS_CORETYPE`` or ``OPENBLAS_L2_SIZE``).

Every pinned case must give the first one's bytes. Two controls run without the
pins (``FURUTA_KERNEL_PINS=0``): this CPU's own kernels, and torch's default
kernels (``ATEN_CPU_CAPABILITY=default``, a CPU without AVX2); on a CPU with
AVX2 they differ from each other, which shows that the comparison can fail.
Prints one table; exit status 1 when a pinned case differs (or a run fails), 0
otherwise. A benchmark, not a test (minutes).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

__all__ = ["CASES", "CONTROLS", "main"]

#: numpy 2.4's dispatch targets above its x86-64-v2 baseline
_NUMPY_DISPATCH = "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"

#: (case, extra environment) trained with the pins; the first is the reference
CASES: tuple[tuple[str, dict[str, str]], ...] = (
    ("this CPU", {}),
    ("MKL SSE4_2", {"MKL_ENABLE_INSTRUCTIONS": "SSE4_2"}),
    ("MKL AVX", {"MKL_ENABLE_INSTRUCTIONS": "AVX"}),
    ("MKL AVX2", {"MKL_ENABLE_INSTRUCTIONS": "AVX2"}),
    ("numpy x86-64-v2", {"NPY_DISABLE_CPU_FEATURES": _NUMPY_DISPATCH}),
    ("numba generic", {"NUMBA_CPU_NAME": "generic"}),
    ("OpenBLAS Haswell", {"OPENBLAS_CORETYPE": "Haswell"}),
    ("OpenBLAS Sandybridge", {"OPENBLAS_CORETYPE": "Sandybridge"}),
)

#: (case, extra environment) trained without the pins
CONTROLS: tuple[tuple[str, dict[str, str]], ...] = (
    ("unpinned, this CPU", {"FURUTA_KERNEL_PINS": "0"}),
    ("unpinned, torch default", {"FURUTA_KERNEL_PINS": "0", "ATEN_CPU_CAPABILITY": "default"}),
)

_OPENBLAS_PRESET = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")


def _train(extra: dict[str, str], timesteps: int, out: Path) -> tuple[str | None, float, str]:
    """Train once in a subprocess; (policy.pt's SHA-256 or None, wall time s, error line)."""
    from furuta_gym.determinism import OFF_VARIABLE, PINS

    env = {k: v for k, v in os.environ.items() if k not in PINS and k != OFF_VARIABLE}
    env.update(extra)
    argv = [
        sys.executable,
        "-m",
        "experiments.cli",
        "train",
        "--algo",
        "ppo",
        "--env",
        "FurutaNav-v0",
        "--residual",
        "lqr",
        "--seed",
        "0",
        "--timesteps",
        str(timesteps),
        "--eval-freq",
        "0",
        "--no-tensorboard",
        "--out",
        str(out),
    ]
    start = time.perf_counter()
    done = subprocess.run(argv, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    weights = out / "policy.pt"
    if done.returncode != 0 or not weights.is_file():
        lines = done.stderr.strip().splitlines()
        return None, seconds, lines[-1] if lines else f"exit {done.returncode}"
    return hashlib.sha256(weights.read_bytes()).hexdigest(), seconds, ""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.train_determinism", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--timesteps", type=int, default=4096, help="per run (default 4096)")
    parser.add_argument("--jobs", type=int, default=2, help="runs at once (default 2)")
    args = parser.parse_args(argv)
    if args.timesteps < 1 or args.jobs < 1:
        parser.error("--timesteps and --jobs must be positive")

    preset = [name for name in _OPENBLAS_PRESET if name in os.environ]
    cases = [
        (name, extra) for name, extra in CASES if not (preset and "OPENBLAS_CORETYPE" in extra)
    ]
    if preset:
        print(f"{' and '.join(preset)} already set here: the OpenBLAS cases are skipped")
    runs = [(name, extra, True) for name, extra in cases]
    runs += [(name, extra, False) for name, extra in CONTROLS]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="furuta-train-determinism-") as tmp:
        with ThreadPoolExecutor(args.jobs) as pool:
            results = list(
                pool.map(
                    lambda item: _train(item[1][1], args.timesteps, Path(tmp) / str(item[0])),
                    enumerate(runs),
                )
            )
    reference = results[0][0]
    failed = False
    print(f"{'case':<26} {'pins':<5} {'policy.pt SHA-256':<18} {'s':>5}  verdict")
    controls = []
    for (name, _, pins), (sha, seconds, error) in zip(runs, results, strict=True):
        if sha is None:
            verdict, failed = f"FAILED: {error}", True
        elif not pins:
            controls.append(sha)
            verdict = "control"
        elif sha == reference:
            verdict = "reference" if name == runs[0][0] else "same"
        else:
            verdict, failed = "DIFFERS", True
        print(
            f"{name:<26} {'yes' if pins else 'no':<5} {(sha or '-')[:16]:<18} "
            f"{seconds:5.0f}  {verdict}"
        )
    if len(controls) == 2:
        print(
            "without the pins: "
            + (
                "the two controls differ (the comparison can fail)"
                if controls[0] != controls[1]
                else "the two controls agree (this CPU runs torch's default kernels anyway?)"
            )
        )
    print(
        f"{'a pinned case differs or failed' if failed else 'every pinned case identical'}, "
        f"{args.timesteps} steps per run, {time.perf_counter() - start:.0f} s in all"
    )
    return 1 if failed else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
