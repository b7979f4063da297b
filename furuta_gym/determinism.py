"""CPU-independent torch kernels: the pins every process that trains or evaluates a policy sets.

Training repeats bit for bit on one machine, but torch picks its CPU kernels by
the instruction set it finds: ATen's vectorized kernels (``default``, ``avx2``,
``avx512``), and MKL's gemm code paths. The same seed then gives different
weights on an AVX2 and on an AVX-512 CPU. :data:`PINS` fixes both to a path
every x86-64 CPU runs:

* ``ATEN_CPU_CAPABILITY=default``: ATen's kernels without explicit vector
  instructions (read once, at torch's first dispatch).
* ``MKL_CBWR=COMPATIBLE``: MKL's conditional numerical reproducibility, the
  code path meant to give the same bits on every x86-64 CPU (read at
  MKL's first call).
* ``ONEDNN_MAX_CPU_ISA=SSE41`` (and its older name ``DNNL_MAX_CPU_ISA``): oneDNN's
  kernels, should an operator reach them.

:func:`apply` sets them in ``os.environ``, which every child process inherits
(the executors' spawned workers, ``furuta tune``'s processes, Ray's workers
started afterwards); it must run before torch's first operator. It is called at
the top of :func:`experiments.cli.main` (every ``furuta`` command, evaluation
included), of ``python -m agents``, of training (:func:`agents.train.train`),
of ``furuta tune``'s workers and of every executor job, and checks, when torch
is already in use, that its capability is the pinned one: a process that ran
torch before the pins raises :class:`KernelPinError` instead of training with
other kernels.

``FURUTA_KERNEL_PINS=0`` in the environment turns the pins off (to measure
what they cost or show what they change; ``python -m
benchmarks.train_determinism``); a run's ``metadata.json`` records which pins
it ran with (:func:`record`).

The simulator is not concerned: numba compiles it for the host CPU without
fast-math, and ``NUMBA_CPU_NAME=generic`` gives the same bytes.
"""

from __future__ import annotations

import os
import sys
from typing import Any

__all__ = ["OFF_VARIABLE", "PINS", "KernelPinError", "apply", "pinned", "record"]

#: environment variable -> pinned value (set before torch's first operator)
PINS: dict[str, str] = {
    "ATEN_CPU_CAPABILITY": "default",
    "MKL_CBWR": "COMPATIBLE",
    "ONEDNN_MAX_CPU_ISA": "SSE41",
    "DNNL_MAX_CPU_ISA": "SSE41",
}

#: ``FURUTA_KERNEL_PINS=0`` turns the pins off (for measurements only)
OFF_VARIABLE = "FURUTA_KERNEL_PINS"

#: what torch.backends.cpu.get_cpu_capability() answers under ATEN_CPU_CAPABILITY=default
_PINNED_CAPABILITY = "DEFAULT"


class KernelPinError(RuntimeError):
    """Torch already runs other kernels than the pinned ones (it was used before :func:`apply`)."""


def pinned() -> bool:
    """Whether the pins are on (``FURUTA_KERNEL_PINS`` is not ``0``)."""
    return os.environ.get(OFF_VARIABLE, "1").strip() != "0"


def apply() -> None:
    """Pin torch's CPU kernels for this process and its children (see the module docstring).

    Sets every variable of :data:`PINS` in ``os.environ``, overriding other
    values (a run's numbers must not depend on them); does nothing under
    ``FURUTA_KERNEL_PINS=0``.

    Raises
    ------
    KernelPinError
        When torch is already imported and dispatches to another capability
        than ``default`` (it ran an operator before the pins were set).
    """
    if not pinned():
        return
    os.environ.update(PINS)
    if "torch" in sys.modules:
        capability = _capability()
        if capability != _PINNED_CAPABILITY:
            raise KernelPinError(
                f"torch already runs its {capability} kernels in this process; call "
                "furuta_gym.determinism.apply() before torch's first operation (or run through "
                "the furuta command, which does), so that results do not depend on the CPU"
            )


def _capability() -> str:
    """The ATen CPU capability torch dispatches to (read once by torch, then fixed)."""
    import torch

    return str(torch.backends.cpu.get_cpu_capability())


def record() -> dict[str, Any]:
    """The pins a run ran with, for its metadata: portable (variable names and values only).

    ``{"pinned": bool, "variables": {name: value}, "torch_cpu_capability": str}``;
    ``variables`` holds the pinned variables' values in this process (or None when unset).
    """
    return {
        "pinned": pinned(),
        "variables": {name: os.environ.get(name) for name in PINS},
        "torch_cpu_capability": _capability() if "torch" in sys.modules else None,
    }
