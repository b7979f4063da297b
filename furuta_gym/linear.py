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

__all__ = ["PUBLISHED_A", "PUBLISHED_B1", "PUBLISHED_B2", "published_model", "reduced_model"]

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
