import math

import numpy as np
import pytest

from furuta_gym import dynamics
from furuta_gym.linear import reduced_model
from furuta_gym.params import FurutaParams

FRICTIONLESS = FurutaParams.table2(c1=0.0, c2=0.0)


@pytest.mark.parametrize(
    "x0",
    [
        [0.0, 0.0, 0.3, 0.0],  # falls from a tilt
        [0.5, 3.0, 0.2, -2.0],  # large mixed motion
        [0.0, 0.0, math.pi - 0.1, 0.0],  # swings through the bottom
    ],
)
def test_frictionless_unforced_motion_conserves_energy(x0):
    E0 = dynamics.total_energy(FRICTIONLESS, x0)
    x = np.array(x0, dtype=float)
    worst = swing = 0.0
    for _ in range(100):  # 10 s in 0.1 s chunks, checking along the way
        x = dynamics.integrate(FRICTIONLESS, x, 0.0, 0.0, 0.1)
        worst = max(worst, abs(dynamics.total_energy(FRICTIONLESS, x) - E0) / abs(E0))
        swing = max(swing, abs(x[2] - x0[2]))
    assert worst < 1e-6
    assert swing > 0.15  # it really moved


def _printed_equation_7_derivative(P: FurutaParams, x: np.ndarray) -> np.ndarray:
    """Equations (6) and (7) exactly as printed in the paper (7 is wrong)."""
    th2, d1, d2 = x[2], x[1], x[3]
    s, c = math.sin(th2), math.cos(th2)
    m11 = P.J1_bar + P.Jx_bar * s**2 + P.J_y * c**2
    m12 = P.m * P.R_h * P.l_cg * c
    f1 = -(P.Jx_bar - P.J_y) * math.sin(2 * th2) * d1 * d2 + P.m * P.R_h * P.l_cg * s * d2**2
    f2 = (
        0.5 * d1**2 * (P.Jx_bar - P.J_y) * math.sin(2 * th2)
        + P.mgl * s
        - P.m * P.R_h * s * d1
        + d1 * d2 * P.m * P.R_h * P.l_cg * s
    )
    M = np.array([[m11, m12], [m12, P.Jz_bar]])
    a1, a2 = np.linalg.solve(M, [f1, f2])
    return np.array([d1, a1, d2, a2])


def test_printed_equation_7_does_not_conserve_energy():
    # The reason dynamics.py derives (7') instead of copying (7).
    x = np.array([0.5, 3.0, 0.2, -2.0])
    E0 = dynamics.total_energy(FRICTIONLESS, x)
    h = 1e-3
    for _ in range(2000):
        k1 = _printed_equation_7_derivative(FRICTIONLESS, x)
        k2 = _printed_equation_7_derivative(FRICTIONLESS, x + h / 2 * k1)
        k3 = _printed_equation_7_derivative(FRICTIONLESS, x + h / 2 * k2)
        k4 = _printed_equation_7_derivative(FRICTIONLESS, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(dynamics.total_energy(FRICTIONLESS, x) - E0) / E0 > 1e-3


@pytest.mark.parametrize("params", [FurutaParams.table2(), FurutaParams.paper_fit()])
def test_jacobian_at_upright_equals_reduced_model(params):
    A, B1, B2 = reduced_model(params)
    eps = 1e-6
    J = np.zeros((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps
        J[:, j] = (
            dynamics.state_derivative(params, e, 0.0) - dynamics.state_derivative(params, -e, 0.0)
        ) / (2 * eps)
    # θ1 is cyclic: nothing depends on it.
    np.testing.assert_allclose(J[:, 0], 0.0, atol=1e-9)
    # Reduced state [θ̇1, θ2, θ̇2] = full-state indices 1, 2, 3.
    np.testing.assert_allclose(J[1:, 1:], A, rtol=1e-7, atol=1e-9)
    zero = np.zeros(4)
    dT1 = (
        dynamics.state_derivative(params, zero, eps) - dynamics.state_derivative(params, zero, -eps)
    ) / (2 * eps)
    np.testing.assert_allclose(dT1[1:], B2[:, 0], rtol=1e-7)
    # The magnets' channel: a pendulum torque m g l_cg w is B1's w column.
    dT2 = (
        dynamics.state_derivative(params, zero, 0.0, eps)
        - dynamics.state_derivative(params, zero, 0.0, -eps)
    ) / (2 * eps)
    np.testing.assert_allclose(dT2[1:] * params.mgl, B1[:, 0], rtol=1e-7)


def test_sign_conventions():
    P = FurutaParams.table2()
    up = np.zeros(4)
    # Positive motor torque accelerates the disk positively and throws the pendulum back.
    d = dynamics.state_derivative(P, up, 0.1)
    assert d[1] > 0 and d[3] < 0
    # Upright is unstable: a positive tilt accelerates further positive.
    d = dynamics.state_derivative(P, [0, 0, 0.01, 0], 0.0)
    assert d[3] > 0 and d[1] < 0
    # A positive pendulum torque (the right coil) tilts it toward +θ2.
    d = dynamics.state_derivative(P, up, 0.0, 1e-3)
    assert d[3] > 0
    # Hanging down (θ2 = π) is stable.
    d = dynamics.state_derivative(P, [0, 0, math.pi + 0.01, 0], 0.0)
    assert d[3] < 0
    # Viscous friction opposes the disk's motion.
    d = dynamics.state_derivative(P, [0, 1.0, 0, 0], 0.0)
    assert d[1] < 0


def test_viscous_and_coulomb_friction_dissipate_energy():
    for params in (FurutaParams.table2(), FurutaParams.table2(c1=0.0, c2=2e-3)):
        x = np.array([0.0, 2.0, math.pi - 0.5, 1.0])
        energies = [dynamics.total_energy(params, x)]
        for _ in range(50):
            x = dynamics.integrate(params, x, 0.0, 0.0, 0.1)
            energies.append(dynamics.total_energy(params, x))
        assert np.all(np.diff(energies) < 1e-12)
        assert energies[-1] < energies[0] - 1e-3


def test_coulomb_friction_is_smooth_and_odd():
    with_c2, without = FurutaParams.table2(c2=1e-3), FurutaParams.table2()

    def friction(v: float) -> float:  # the friction's share of θ̈2 at speed v
        x = [0.0, 0.0, math.pi, v]
        return (
            dynamics.state_derivative(with_c2, x, 0.0) - dynamics.state_derivative(without, x, 0.0)
        )[3]

    assert friction(0.0) == 0.0
    assert friction(-1.0) == pytest.approx(-friction(1.0))
    assert friction(1.0) < 0.0  # opposes the motion
    # Saturates like tanh(v / 0.01): ~1 at 1 rad/s, a finite slope near rest.
    assert friction(1e-4) / friction(1.0) == pytest.approx(
        math.tanh(1e-2) / math.tanh(100), rel=1e-6
    )


def test_batches_match_single_states():
    P = FurutaParams.table2()
    rng = np.random.default_rng(0)
    X = rng.normal(size=(5, 4))
    T1 = rng.normal(size=5) * 0.1
    T2 = rng.normal(size=5) * 1e-3
    batch = dynamics.state_derivative(P, X, T1, T2)
    single = np.array([dynamics.state_derivative(P, X[i], T1[i], T2[i]) for i in range(5)])
    np.testing.assert_array_equal(batch, single)
    out = dynamics.integrate(P, X, T1, T2, 0.05)
    assert out.shape == (5, 4)
    np.testing.assert_array_equal(out[2], dynamics.integrate(P, X[2], T1[2], T2[2], 0.05))
    assert np.all(X == rng.__class__(np.random.PCG64(0)).normal(size=(5, 4)))  # input untouched


def test_integrate_is_rk4_of_the_requested_step():
    P = FurutaParams.table2()
    x0 = np.array([0.0, 0.0, 0.2, 0.0])
    coarse = dynamics.integrate(P, x0, 0.0, 0.0, 0.5, dt=1e-3)
    fine = dynamics.integrate(P, x0, 0.0, 0.0, 0.5, dt=5e-4)
    # Fourth order: halving the step shrinks the error ~16x; both are tiny.
    assert np.max(np.abs(coarse - fine)) < 1e-9
    assert np.max(np.abs(coarse - fine)) > 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration": 0.0105}, "whole number"),
        ({"duration": -1.0}, "duration"),
        ({"dt": 0.0}, "dt"),
        ({"dt": math.nan}, "dt"),
        ({"x": [0.0, 0.0, 0.0]}, "shape"),
        ({"x": [0.0, 0.0, math.nan, 0.0]}, "finite"),
        ({"torque": [0.1, 0.2]}, "torque"),
        ({"torque": math.inf}, "finite"),
    ],
)
def test_integrate_rejects_bad_input(kwargs, match):
    args = {"x": np.zeros(4), "torque": 0.0, "pendulum_torque": 0.0, "duration": 0.1, "dt": 1e-3}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        dynamics.integrate(FurutaParams.table2(), **args)


def test_total_energy_of_upright_rest_is_the_potential():
    P = FurutaParams.table2()
    assert dynamics.total_energy(P, np.zeros(4)) == pytest.approx(P.mgl)
    with pytest.raises(ValueError, match="shape"):
        dynamics.total_energy(P, np.zeros(3))
