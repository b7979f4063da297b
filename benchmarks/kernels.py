"""The bare integrator: what a control step would cost with nothing but RK4.

:func:`bare_rk4` advances N plants by ``substeps`` steps of
:func:`furuta_gym.dynamics.rk4_step` (the project's one integrator, not a
copy), with each plant's own coefficient row and a constant motor torque: no
magnets, sensors, commands, rewards or bookkeeping. It is the reference of the
"half the cost of the bare RK4" target: the vector env's steps/s divided by
this kernel's is the fraction of a step spent integrating.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from furuta_gym.dynamics import rk4_step, unpack_coefficients

__all__ = ["bare_rk4"]


@nb.njit(cache=True, error_model="numpy")
def _bare_rk4(coef, x, torque, h, substeps):
    for i in range(x.shape[0]):
        c = unpack_coefficients(coef[i])
        th1, dth1, th2, dth2 = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
        for _ in range(substeps):
            th1, dth1, th2, dth2 = rk4_step(c, th1, dth1, th2, dth2, torque[i], 0.0, h)
        x[i, 0] = th1
        x[i, 1] = dth1
        x[i, 2] = th2
        x[i, 3] = dth2


def bare_rk4(coef: np.ndarray, x: np.ndarray, torque: np.ndarray, h: float, substeps: int) -> None:
    """Advance every row of ``x`` (N, 4) in place by ``substeps`` RK4 steps of ``h`` s.

    Parameters
    ----------
    coef : ndarray, shape (N, N_COEF)
        Rows of :func:`furuta_gym.dynamics.coefficients`.
    x : ndarray, shape (N, 4)
        States ``[θ1, θ̇1, θ2, θ̇2]`` (rad, rad/s), overwritten.
    torque : ndarray, shape (N,)
        Motor torque T1 of each plant, N·m, held constant.
    h : float
        RK4 step, s.
    substeps : int
        Number of RK4 steps.
    """
    _bare_rk4(coef, x, torque, float(h), int(substeps))
