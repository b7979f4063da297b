"""Input validation shared by the baselines modules (private)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["as_matrix", "check_positive", "check_state_space", "check_synthesis_data"]


def as_matrix(
    value: Any, name: str, shape: tuple[int | None, int | None] | None = None
) -> np.ndarray:
    """A finite, real, two-dimensional float copy of ``value``.

    Parameters
    ----------
    value : array_like
        The matrix.
    name : str
        Its name, for the error messages.
    shape : tuple of (int or None), optional
        Expected shape; ``None`` entries are not checked.

    Raises
    ------
    ValueError
        If ``value`` is not a real 2-D array of the expected shape with finite entries.
    """
    if np.iscomplexobj(value):
        raise ValueError(f"{name} must be real, got a complex array")
    try:
        arr = np.array(value, dtype=float, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real numeric matrix, got {value!r}") from exc
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D matrix, got an array of shape {arr.shape}")
    if shape is not None:
        for axis, (got, want) in enumerate(zip(arr.shape, shape, strict=True)):
            if want is not None and got != want:
                raise ValueError(
                    f"{name} has shape {arr.shape}, expected "
                    f"{tuple('*' if s is None else s for s in shape)} (mismatch on axis {axis})"
                )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has non-finite entries (NaN or inf)")
    return arr


def check_positive(value: Any, name: str) -> float:
    """``value`` as a float, which must be finite and strictly positive (else ValueError)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out) or out <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return out


def check_state_space(
    A: Any, B: Any, C: Any, D: Any = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validated float copies of (A, B, C, D); ``D=None`` means zero. Raises ValueError."""
    A = as_matrix(A, "A")
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = as_matrix(B, "B", (n, None))
    C = as_matrix(C, "C", (None, n))
    p, q = C.shape[0], B.shape[1]
    if p == 0 or q == 0:
        raise ValueError(
            f"the system needs at least one input and one output, got B {B.shape}, C {C.shape}"
        )
    D = np.zeros((p, q)) if D is None else as_matrix(D, "D", (p, q))
    return A, B, C, D


def check_synthesis_data(
    A: Any, B1: Any, B2: Any, C1: Any, D12: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validated float copies of the plant (10)-(11): A (n×n), B1 (n×q), B2 (n×m), C1 (p×n),
    D12 (p×m). Raises ValueError on a wrong shape, an empty dimension or a non-finite entry."""
    A = as_matrix(A, "A")
    n = A.shape[0]
    if A.shape != (n, n) or n == 0:
        raise ValueError(f"A must be square and non-empty, got shape {A.shape}")
    B1 = as_matrix(B1, "B1", (n, None))
    B2 = as_matrix(B2, "B2", (n, None))
    C1 = as_matrix(C1, "C1", (None, n))
    D12 = as_matrix(D12, "D12", (C1.shape[0], B2.shape[1]))
    for name, size in (
        ("B1 columns", B1.shape[1]),
        ("B2 columns", B2.shape[1]),
        ("C1 rows", C1.shape[0]),
    ):
        if size == 0:
            raise ValueError(f"{name}: need at least one, got 0")
    return A, B1, B2, C1, D12
