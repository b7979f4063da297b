"""The linear model (10) of the paper around the upright equilibrium.

The reduced state of the design is ``x = [θ̇1, θ2, θ̇2]`` (rad/s, rad, rad/s),
the control input is the motor torque ``u = T1`` (N·m), and the perturbation
is ``ω = [w, ẇ]``, where ``w`` (rad) is the equivalent tilt of the magnets:
"θ2 is modified as θ2 + w" (section 4.1), i.e. a torque ``m·g·l_cg·w`` on the
pendulum joint, plus the kinematic term ``ẇ`` in the θ2 row.

    ẋ = A x + B2 u + B1 ω                                             (10)
"""

from __future__ import annotations

import numpy as np

from furuta_gym.params import FurutaParams

__all__ = [
    "PUBLISHED_A",
    "PUBLISHED_B1",
    "PUBLISHED_B2",
    "fit_to_published",
    "published_model",
    "reduced_model",
]

# Section 5.2 of the paper, "from Table 2" (Table 2 as printed does not give
# them exactly: see FurutaParams.paper_fit).
PUBLISHED_A = np.array(
    [
        [-1.1379, -28.769, 0.0],
        [0.0, 0.0, 1.0],
        [0.7219, 50.229, 0.0],
    ]
)
PUBLISHED_B1 = np.array([[-28.769, 0.0], [0.0, 1.0], [50.229, 0.0]])
PUBLISHED_B2 = np.array([[318.7], [0.0], [-202.2]])
for _m in (PUBLISHED_A, PUBLISHED_B1, PUBLISHED_B2):
    _m.setflags(write=False)


def published_model() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Copies of the published (A, B1, B2) of section 5.2."""
    return PUBLISHED_A.copy(), PUBLISHED_B1.copy(), PUBLISHED_B2.copy()


def reduced_model(params: FurutaParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matrices (A, B1, B2) of equation (10) for the given parameters.

    From the linearization (8)-(9) at θ2 = 0:

    * ``A = [[-J̄z c1/p, -m² l² R_h g/p, 0], [0, 0, 1], [m R_h l c1/p, m g l (J̄1+J_y)/p, 0]]``
    * ``B1 = [[-m² l² R_h g/p, 0], [0, 1], [m g l (J̄1+J_y)/p, 0]]``
    * ``B2 = [[J̄z/p], [0], [-m l R_h/p]]``

    with ``l = l_cg``. Shapes are (3, 3), (3, 2) and (3, 1).
    """
    if not isinstance(params, FurutaParams):
        raise TypeError(f"reduced_model expects FurutaParams, got {type(params).__name__}")
    P = params
    p = P.p
    coupling = P.m * P.R_h * P.l_cg
    a01 = -(P.m**2) * P.l_cg**2 * P.R_h * P.g / p
    a21 = P.mgl * (P.J1_bar + P.J_y) / p
    A = np.array(
        [
            [-P.Jz_bar * P.c1 / p, a01, 0.0],
            [0.0, 0.0, 1.0],
            [coupling * P.c1 / p, a21, 0.0],
        ]
    )
    B1 = np.array([[a01, 0.0], [0.0, 1.0], [a21, 0.0]])
    B2 = np.array([[P.Jz_bar / p], [0.0], [-coupling / p]])
    return A, B1, B2


def fit_to_published(
    free: tuple[str, ...] = ("J1", "c1", "m_r"), start: FurutaParams | None = None
) -> tuple[FurutaParams, float]:
    """Fit parameters so that :func:`reduced_model` matches section 5.2.

    Minimizes the sum of squared relative errors of the six nonzero entries of
    the published A and B2 (B1 shares A's second column) over the fields named
    in ``free``, starting from Table 2.

    Returns
    -------
    params : FurutaParams
        The fitted parameters (unrounded).
    max_rel_error : float
        The largest relative error over the nonzero entries of A, B1, B2.
    """
    from scipy.optimize import least_squares  # optional at import time

    base = start if start is not None else FurutaParams.table2()
    published = np.concatenate([PUBLISHED_A.ravel(), PUBLISHED_B1.ravel(), PUBLISHED_B2.ravel()])
    nonzero = published != 0.0

    def residual(z: np.ndarray) -> np.ndarray:
        try:
            candidate = base.replace(**dict(zip(free, z, strict=True)))
        except ValueError:
            return np.full(int(nonzero.sum()), 1e3)
        A, B1, B2 = reduced_model(candidate)
        model = np.concatenate([A.ravel(), B1.ravel(), B2.ravel()])
        return model[nonzero] / published[nonzero] - 1.0

    z0 = np.array([getattr(base, name) for name in free])
    sol = least_squares(residual, z0, x_scale=np.abs(z0))
    fitted = base.replace(**dict(zip(free, sol.x, strict=True)))
    return fitted, float(np.max(np.abs(residual(sol.x))))
