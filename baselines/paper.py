"""Constants of the H∞-LMI design of Pujol-Vazquez et al. (2018), sections 4.2 and 5.2.

The design works on the reduced state ``x = [θ̇1, θ2, θ̇2]`` (rad/s, rad, rad/s) of the
linear model (10); the control input is the motor torque ``u = T1`` (N·m) and the
perturbation is ``ω = [w, ẇ]`` (rad, rad/s). The plant matrices themselves are
:data:`furuta_gym.linear.PUBLISHED_A`, ``PUBLISHED_B1`` and ``PUBLISHED_B2``.

Every array here is read-only.

Constants
---------
PAPER_K : ndarray, shape (1, 3)
    The published gain of eq. (15), ``u = +K x``: N·m per (rad/s, rad, rad/s).
PAPER_GAMMA : float
    The H∞ bound γ reported with (15) (dimensionless: z and ω are both scaled).
PAPER_C1 : ndarray, shape (4, 3)
    Performance output matrix of eq. (11): ``z = C1 x + D12 u``, ``C1 = [0.1·I3; 0 0 0]``.
PAPER_D12 : ndarray, shape (4, 1)
    ``D12 = [0, 0, 0, 1]^T`` of eq. (11).
PAPER_SCALE : float
    The factor 0.3 of eq. (16) that "compensates internal gains" of the ECP hardware.
PAPER_COMPENSATOR_A, PAPER_COMPENSATOR_B : float
    The first-order compensator of eq. (16), ``ṗi = A·pi + B·θi`` with
    ``A = −10`` (1/s) and ``B = 5`` (1/s), i = 1, 2. Below 10 rad/s, ``ṗi ≈ 0.5·θ̇i``.
PAPER_CONTROL_LAW_16 : str
    Eq. (16) written out, for reports.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "PAPER_C1",
    "PAPER_COMPENSATOR_A",
    "PAPER_COMPENSATOR_B",
    "PAPER_CONTROL_LAW_16",
    "PAPER_D12",
    "PAPER_GAMMA",
    "PAPER_K",
    "PAPER_SCALE",
]

# Eq. (15): u = [0.1627 4.5475 0.7761] x, with x = [θ̇1, θ2, θ̇2].
PAPER_K = np.array([[0.1627, 4.5475, 0.7761]])

# The H∞ gain reported with (15).
PAPER_GAMMA = 4.9139

# Eq. (11): z = [θ̇1, θ2, θ̇2, u]^T = C1 x + D12 u.
PAPER_C1 = np.vstack([0.1 * np.eye(3), np.zeros((1, 3))])
PAPER_D12 = np.array([[0.0], [0.0], [0.0], [1.0]])

# Eq. (16): u = 0.3 (0.1627 ṗ1 + 4.5475 θ2 + 0.7761 ṗ2), ṗi = −10 pi + 5 θi.
PAPER_SCALE = 0.3
PAPER_COMPENSATOR_A = -10.0
PAPER_COMPENSATOR_B = 5.0
PAPER_CONTROL_LAW_16 = "u = 0.3 (0.1627 ṗ1 + 4.5475 θ2 + 0.7761 ṗ2),  ṗi = −10 pi + 5 θi"

for _arr in (PAPER_K, PAPER_C1, PAPER_D12):
    _arr.setflags(write=False)
del _arr
