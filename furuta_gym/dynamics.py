"""Nonlinear equations of motion of the Furuta pendulum, and their RK4 integrator.

State and sign conventions (used everywhere in furuta_gym)
----------------------------------------------------------
``x = [θ1, θ̇1, θ2, θ̇2]``:

* θ1 (rad): load-disk angle. Positive is clockwise seen from above, so that
  the right push-button (SW2, command +1) turns the disk clockwise as in the
  paper's fig. 11.
* θ2 (rad): pendulum angle, 0 upright. Positive θ2 is a tilt toward the
  direction of positive θ1 (tangential to the disk).
* T1 (N·m): motor torque on the disk, positive in the +θ1 direction.
* T2 (N·m): external torque on the pendulum joint, positive in the +θ2
  direction. The magnets of the MDC device act through it.

With these conventions, positive T1 accelerates θ1 positively and throws the
pendulum back (θ̈2 < 0), gravity makes θ2 = 0 unstable (θ̈2 ∝ +θ2), and a
positive T2 pulls the pendulum toward +θ2, which a balancing controller
follows by turning the disk toward +θ1.

Equations of motion
-------------------
From the energies (1)-(4), L = K1 + K2 + K3 - U, the mass matrix is

    M11 = J̄1 + J̄x sin²θ2 + J_y cos²θ2,   M12 = m R_h l_cg cos θ2,   M22 = J̄z

and the Euler-Lagrange equations (5), with viscous friction c1 on the disk and
Coulomb friction c2 on the pendulum (appendix 9.1), are

    M11 θ̈1 + M12 θ̈2 + (J̄x - J_y) sin(2θ2) θ̇1 θ̇2 - m R_h l_cg sin θ2 θ̇2² + c1 θ̇1 = T1     (6)
    M12 θ̈1 + J̄z θ̈2 - ½ (J̄x - J_y) sin(2θ2) θ̇1² - m g l_cg sin θ2 = T2 - c2 σ(θ̇2)   (7')

Equation (6) is the paper's. Equation (7) as printed is NOT what the
Lagrangian gives: it carries a term ``+ m R_h sin(θ2) θ̇1`` that has no source
in (1)-(4) (it is not even dimensionally a torque), and a term
``- θ̇1 θ̇2 m R_h l_cg sin θ2`` that in fact cancels between d/dt(∂L/∂θ̇2) and
∂L/∂θ2. (7') above is the correct equation; the energy-conservation test in
tests/furuta_gym/test_dynamics.py fails for the printed one.

Coulomb friction is smoothed as ``σ(θ̇2) = tanh(θ̇2 / c2_smoothing)``
(c2_smoothing = 0.01 rad/s by default): the discontinuous sign() of the
appendix makes a fixed-step integrator chatter around θ̇2 = 0.

Integration
-----------
Fixed-step classical Runge-Kutta (RK4), 1 ms by default, compiled with numba.
:func:`rk4_step` is the only integrator; the environments, the vector
environments and :func:`integrate` all call it.

Compiled code takes the coefficients as a tuple of floats
(:func:`unpack_coefficients`), not as an array row: a row view is
reference-counted on every inlined call (atomic NRT increments and
decrements), which cost a third of the integration time. The kernels use
numba's ``error_model="numpy"``: a division by zero gives inf or NaN (caught
as a diverged state) instead of raising, which spares a test and a branch
per division. The mass matrix is positive definite, so ``det > 0`` for any
physical parameters and the results are the same bit for bit.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import ArrayLike

from furuta_gym.params import FurutaParams

__all__ = [
    "N_COEF",
    "coefficients",
    "integrate",
    "rk4_step",
    "state_derivative",
    "total_energy",
    "unpack_coefficients",
]

# Layout of the coefficient vector built by `coefficients` (one row per env).
C_J1BAR = 0  # J̄1 = J1 + m R_h², kg·m²
C_JXBAR = 1  # J̄x, kg·m²
C_JY = 2  # J_y, kg·m²
C_JZBAR = 3  # J̄z, kg·m²
C_H = 4  # m R_h l_cg, kg·m²
C_MGL = 5  # m g l_cg, N·m
C_C1 = 6  # c1, N·m·s/rad
C_C2 = 7  # c2, N·m
C_EPS = 8  # c2_smoothing, rad/s
N_COEF = 9


def coefficients(params: FurutaParams) -> np.ndarray:
    """Pack the constants of the equations of motion into a float64 vector (N_COEF,)."""
    if not isinstance(params, FurutaParams):
        raise TypeError(f"expected FurutaParams, got {type(params).__name__}")
    P = params
    return np.array(
        [
            P.J1_bar,
            P.Jx_bar,
            P.J_y,
            P.Jz_bar,
            P.m * P.R_h * P.l_cg,
            P.mgl,
            P.c1,
            P.c2,
            P.c2_smoothing,
        ],
        dtype=np.float64,
    )


@nb.njit(cache=True, inline="always")
def unpack_coefficients(row):
    """A coefficient row (N_COEF,) as a tuple of floats, for :func:`rk4_step` in a kernel."""
    return (
        row[C_J1BAR],
        row[C_JXBAR],
        row[C_JY],
        row[C_JZBAR],
        row[C_H],
        row[C_MGL],
        row[C_C1],
        row[C_C2],
        row[C_EPS],
    )


@nb.njit(cache=True, inline="always")
def accelerations(coef, th2, dth1, dth2, T1, T2):
    """(θ̈1, θ̈2) from equations (6) and (7'), for torques T1 (disk) and T2 (pendulum).

    ``coef`` is the vector of :func:`coefficients` or its :func:`unpack_coefficients` tuple.
    """
    s = math.sin(th2)
    c = math.cos(th2)
    dj = coef[C_JXBAR] - coef[C_JY]
    h = coef[C_H]
    m11 = coef[C_J1BAR] + coef[C_JXBAR] * s * s + coef[C_JY] * c * c
    m12 = h * c
    m22 = coef[C_JZBAR]
    f1 = T1 - coef[C_C1] * dth1 - 2.0 * dj * s * c * dth1 * dth2 + h * s * dth2 * dth2
    f2 = T2 + dj * s * c * dth1 * dth1 + coef[C_MGL] * s
    if coef[C_C2] > 0.0:
        f2 -= coef[C_C2] * math.tanh(dth2 / coef[C_EPS])
    det = m11 * m22 - m12 * m12
    return (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det


@nb.njit(cache=True, inline="always")
def rk4_step(coef, th1, dth1, th2, dth2, T1, T2, h):
    """One classical RK4 step of length h (s) with the torques held constant.

    Returns the new (θ1, θ̇1, θ2, θ̇2).
    """
    a1, b1 = accelerations(coef, th2, dth1, dth2, T1, T2)
    k1 = (dth1, a1, dth2, b1)
    hh = 0.5 * h
    a2, b2 = accelerations(coef, th2 + hh * k1[2], dth1 + hh * a1, dth2 + hh * b1, T1, T2)
    k2 = (dth1 + hh * a1, a2, dth2 + hh * b1, b2)
    a3, b3 = accelerations(coef, th2 + hh * k2[2], dth1 + hh * a2, dth2 + hh * b2, T1, T2)
    k3 = (dth1 + hh * a2, a3, dth2 + hh * b2, b3)
    a4, b4 = accelerations(coef, th2 + h * k3[2], dth1 + h * a3, dth2 + h * b3, T1, T2)
    k4 = (dth1 + h * a3, a4, dth2 + h * b3, b4)
    w = h / 6.0
    return (
        th1 + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        dth1 + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        th2 + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        dth2 + w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
    )


@nb.njit(cache=True, error_model="numpy")
def _derivative_batch(coef, x, T1, T2, out):
    c = unpack_coefficients(coef)
    for i in range(x.shape[0]):
        a, b = accelerations(c, x[i, 2], x[i, 1], x[i, 3], T1[i], T2[i])
        out[i, 0] = x[i, 1]
        out[i, 1] = a
        out[i, 2] = x[i, 3]
        out[i, 3] = b


@nb.njit(cache=True, error_model="numpy")
def _integrate_batch(coef, x, T1, T2, h, n_steps):
    c = unpack_coefficients(coef)
    for i in range(x.shape[0]):
        th1, dth1, th2, dth2 = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
        for _ in range(n_steps):
            th1, dth1, th2, dth2 = rk4_step(c, th1, dth1, th2, dth2, T1[i], T2[i], h)
        x[i, 0] = th1
        x[i, 1] = dth1
        x[i, 2] = th2
        x[i, 3] = dth2


def _as_batch(params: FurutaParams, x: ArrayLike, torque: ArrayLike, pendulum_torque: ArrayLike):
    """Validate inputs; return (coef, x (N,4) copy, T1 (N,), T2 (N,), was_single)."""
    coef = coefficients(params)
    xa = np.array(x, dtype=np.float64)  # a copy
    single = xa.ndim == 1
    if single:
        xa = xa[None, :]
    if xa.ndim != 2 or xa.shape[1] != 4:
        raise ValueError(f"x must have shape (4,) or (N, 4) = [θ1, θ̇1, θ2, θ̇2], got {np.shape(x)}")
    n = xa.shape[0]
    out = []
    for name, value in (("torque", torque), ("pendulum_torque", pendulum_torque)):
        v = np.asarray(value, dtype=np.float64)
        if v.ndim == 0:
            v = np.full(n, float(v))
        elif v.shape != (n,):
            raise ValueError(f"{name} must be a scalar or have shape ({n},), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be finite")
        out.append(np.ascontiguousarray(v))
    if not np.all(np.isfinite(xa)):
        raise ValueError("x must be finite")
    return coef, xa, out[0], out[1], single


def state_derivative(
    params: FurutaParams, x: ArrayLike, torque: ArrayLike, pendulum_torque: ArrayLike = 0.0
) -> np.ndarray:
    """ẋ = f(x, T1, T2) of the nonlinear model (6), (7').

    Parameters
    ----------
    params : FurutaParams
    x : array_like, shape (4,) or (N, 4)
        ``[θ1, θ̇1, θ2, θ̇2]`` in rad and rad/s, θ2 = 0 upright.
    torque : float or array_like (N,)
        Motor torque T1 on the disk, N·m.
    pendulum_torque : float or array_like (N,)
        External torque T2 on the pendulum joint, N·m (the magnets' channel).

    Returns
    -------
    numpy.ndarray
        ``[θ̇1, θ̈1, θ̇2, θ̈2]``, the same shape as ``x``.
    """
    coef, xa, T1, T2, single = _as_batch(params, x, torque, pendulum_torque)
    out = np.empty_like(xa)
    _derivative_batch(coef, xa, T1, T2, out)
    return out[0] if single else out


def total_energy(params: FurutaParams, x: ArrayLike) -> np.ndarray | float:
    """Total mechanical energy K1 + K2 + K3 + U of equations (1)-(4), J.

    ``U = m g l_cg cos θ2`` (4), so the upright rest state has energy m g l_cg.
    Accepts ``x`` of shape (4,) or (N, 4).
    """
    xa = np.asarray(x, dtype=np.float64)
    if xa.shape[-1:] != (4,) or xa.ndim > 2:
        raise ValueError(f"x must have shape (4,) or (N, 4), got {xa.shape}")
    P = params
    th2, dth1, dth2 = xa[..., 2], xa[..., 1], xa[..., 3]
    s, c = np.sin(th2), np.cos(th2)
    m11 = P.J1_bar + P.Jx_bar * s**2 + P.J_y * c**2
    m12 = P.m * P.R_h * P.l_cg * c
    kinetic = 0.5 * m11 * dth1**2 + m12 * dth1 * dth2 + 0.5 * P.Jz_bar * dth2**2
    energy = kinetic + P.mgl * c
    return float(energy) if xa.ndim == 1 else energy


def integrate(
    params: FurutaParams,
    x: ArrayLike,
    torque: ArrayLike,
    pendulum_torque: ArrayLike,
    duration: float,
    dt: float = 1e-3,
) -> np.ndarray:
    """State after ``duration`` seconds with constant torques, by RK4 steps of ``dt``.

    Uses :func:`rk4_step`, the integrator of the environments. ``duration``
    must be a whole number of steps ``dt`` (to 1e-9 relative).

    Parameters
    ----------
    params : FurutaParams
    x : array_like, shape (4,) or (N, 4)
        Initial ``[θ1, θ̇1, θ2, θ̇2]``.
    torque, pendulum_torque : float or array_like (N,)
        T1 and T2, N·m, held for the whole duration.
    duration : float
        Seconds, >= 0.
    dt : float
        RK4 step, s (1 ms, the environments' default).
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a positive finite number of seconds, got {dt!r}")
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ValueError(f"duration must be a finite number of seconds >= 0, got {duration!r}")
    n_steps = round(duration / dt)
    if abs(n_steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"duration {duration!r} s is not a whole number of steps dt = {dt!r} s")
    coef, xa, T1, T2, single = _as_batch(params, x, torque, pendulum_torque)
    _integrate_batch(coef, xa, T1, T2, float(dt), int(n_steps))
    return xa[0] if single else xa
