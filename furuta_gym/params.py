"""Physical parameters of the ECP Model 220 rotary inverted pendulum.

Symbols follow Pujol-Vazquez et al. (2018), Table 1, with the values of Table 2.
Every quantity is in SI units. The derived quantities of section 3 (m, l_cg,
J_x, J_y, J_z, J̄1, J̄x, J̄z and the determinant p of section 4.1) are properties.

Two named sets are provided:

* :meth:`FurutaParams.table2` -- Table 2 exactly as printed.
* :meth:`FurutaParams.paper_fit` -- effective values whose linear model (10)
  reproduces the matrices A, B1, B2 published in section 5.2 to within 0.1 %
  on every nonzero entry (Table 2 as printed is 2-8 % off them). See
  :func:`furuta_gym.linear.fit_to_published` for how they were found.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

import numpy as np

from furuta_gym.safeio import short

__all__ = ["FurutaParams"]

# Fields that must be strictly positive; the others must be >= 0.
_POSITIVE = ("m_r", "m_w", "y_m", "y_r", "L_r", "R_w", "J1", "R_h", "g", "c2_smoothing")


@dataclass(frozen=True)
class FurutaParams:
    """Parameters of the Furuta pendulum (Table 1 of the paper), in SI units.

    Parameters
    ----------
    m_r : float
        Mass of the pendulum rod, kg.
    m_w : float
        Mass of the weight attached to the rod, kg.
    y_m : float
        Distance from the pivot O2 to the weight, m.
    y_r : float
        Distance from the pivot O2 to the top of the rod, m (Table 1's Y_r).
    L_r : float
        Length of the rod, m.
    R_w : float
        Radius of the weight, m.
    J1 : float
        Moment of inertia of everything that turns rigidly with the load disk, kg·m².
    R_h : float
        Distance between the disk axis O1 and the pendulum pivot O2, m.
    c1 : float
        Viscous friction on the load disk, N·m·s/rad.
    g : float
        Gravitational acceleration, m/s².
    c2 : float
        Coulomb friction torque on the pendulum joint, N·m (appendix 9.1). Zero
        by default, as the paper neglects it.
    c2_smoothing : float
        Velocity scale of the smooth Coulomb model ``c2·tanh(θ̇2 / c2_smoothing)``,
        rad/s. A discontinuous ``sign`` would make fixed-step RK4 chatter.
    m_a : float
        Extra point mass on the pendulum, kg (for example the ferromagnetic
        attachment of the MDC device, which the paper's Table 2 leaves out).
    y_a : float
        Distance from the pivot O2 to the extra mass, m.

    Notes
    -----
    The inertias J_x, J_y, J_z are the paper's (section 3): the rod's and the
    weight's own inertias summed, without the parallel-axis terms that move
    them to the combined centre of mass. Those terms would add
    Σ m_i (d_i - l_cg)² ≈ 4.7e-4 kg·m² (10 %) to J̄z. We keep the paper's model,
    because its published matrices were computed with it.
    """

    m_r: float = 0.039
    m_w: float = 0.018
    y_m: float = 0.39
    y_r: float = 0.43
    L_r: float = 0.47
    R_w: float = 0.025
    J1: float = 0.003
    R_h: float = 0.194
    c1: float = 3.5e-3
    g: float = 9.8
    c2: float = 0.0
    c2_smoothing: float = 1e-2
    m_a: float = 0.0
    y_a: float = 0.39

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ValueError(f"FurutaParams.{f.name} must be a real number, got {short(value)}")
            if not math.isfinite(value):
                raise ValueError(f"FurutaParams.{f.name} must be finite, got {short(value)}")
            if f.name in _POSITIVE and value <= 0.0:
                raise ValueError(f"FurutaParams.{f.name} must be positive, got {short(value)}")
            if value < 0.0:
                raise ValueError(f"FurutaParams.{f.name} must be non-negative, got {short(value)}")
            object.__setattr__(self, f.name, float(value))
        if self.l_cg <= 0.0:
            raise ValueError(
                f"FurutaParams gives l_cg = {self.l_cg!r} m: the pendulum's centre of mass "
                "must lie above the pivot (check y_r, L_r, y_m)"
            )

    # ------------------------------------------------------------------ sets
    @classmethod
    def table2(cls, **overrides: float) -> FurutaParams:
        """Table 2 of the paper, as printed (c1 = 3.5e-3 N·m·s)."""
        return dataclasses.replace(cls(), **overrides)

    @classmethod
    def paper_fit(cls, **overrides: float) -> FurutaParams:
        """Effective values that reproduce the published A, B1, B2 (section 5.2).

        Table 2 with three values changed, found by :func:`furuta_gym.linear.fit_to_published`
        (least squares on the relative error of the six nonzero entries of A
        and B2; B1's entries are A's second column and a 1):

        ========  =========  ============
        field     Table 2    paper_fit
        ========  =========  ============
        J1        3.0e-3     2.7909e-3
        c1        3.5e-3     3.5707e-3
        m_r       0.039      0.038538
        ========  =========  ============

        Every nonzero entry of the resulting linear model is within 0.1 % of
        the published one (Table 2 as printed: up to 8.3 % off).
        """
        return dataclasses.replace(cls(J1=2.7909e-3, c1=3.5707e-3, m_r=0.038538), **overrides)

    def replace(self, **changes: float) -> FurutaParams:
        """A copy with some fields changed (validated like the constructor)."""
        return dataclasses.replace(self, **changes)

    # --------------------------------------------------------------- derived
    @property
    def m(self) -> float:
        """Total pendulum mass m = m_r + m_w (+ m_a), kg."""
        return self.m_r + self.m_w + self.m_a

    @property
    def l_cg(self) -> float:
        """Distance from the pivot to the pendulum's centre of mass, m (section 3)."""
        moment = self.m_r * (self.y_r - 0.5 * self.L_r) + self.m_w * self.y_m + self.m_a * self.y_a
        return moment / self.m

    @property
    def J_x(self) -> float:
        """Pendulum inertia about x (perpendicular to the rod and the joint axis), kg·m²."""
        return self.m_r * self.L_r**2 / 12.0 + 0.25 * self.m_w * self.R_w**2

    @property
    def J_y(self) -> float:
        """Pendulum inertia about y (along the rod), kg·m²."""
        return 0.25 * self.m_w * self.R_w**2

    @property
    def J_z(self) -> float:
        """Pendulum inertia about z (the pendulum joint axis), kg·m²."""
        return self.m_r * self.L_r**2 / 12.0 + 0.5 * self.m_w * self.R_w**2

    @property
    def J1_bar(self) -> float:
        """J̄1 = J1 + m·R_h², kg·m²."""
        return self.J1 + self.m * self.R_h**2

    @property
    def Jx_bar(self) -> float:
        """J̄x = J_x + m·l_cg², kg·m²."""
        return self.J_x + self.m * self.l_cg**2

    @property
    def Jz_bar(self) -> float:
        """J̄z = J_z + m·l_cg², the pendulum's inertia about its joint, kg·m²."""
        return self.J_z + self.m * self.l_cg**2

    @property
    def p(self) -> float:
        """Determinant of the upright mass matrix, p = J̄z(J̄1 + J_y) − (m·R_h·l_cg)², kg²·m⁴."""
        return self.Jz_bar * (self.J1_bar + self.J_y) - (self.m * self.R_h * self.l_cg) ** 2

    @property
    def mgl(self) -> float:
        """Gravity torque scale m·g·l_cg, N·m per rad (also the magnets' gain from w to torque)."""
        return self.m * self.g * self.l_cg

    def as_dict(self) -> dict[str, float]:
        """The fields as a plain dict (for metadata and reports)."""
        return dataclasses.asdict(self)
