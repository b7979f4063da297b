"""agents.linearize: a trained agent's gain at upright, against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from agents import load_policy, train
from agents.linearize import LayoutError, linearize_policy

LIMIT, DT = 0.2, 0.01


@pytest.fixture(scope="module", params=["ppo", "sac"])
def policy(request, tmp_path_factory, kit):
    out = tmp_path_factory.mktemp("linearize") / request.param
    return load_policy(train(kit.tiny_config(request.param, out)))


def _fd_gain(policy, h: float = 1e-3) -> np.ndarray:
    out = np.zeros(4)
    for i in range(4):
        plus, minus = np.zeros(5, np.float32), np.zeros(5, np.float32)
        plus[i], minus[i] = h, -h
        out[i] = (policy.predict(plus)[0][0] - policy.predict(minus)[0][0]) / (2 * h)
    return LIMIT * out


def test_gain_matches_finite_differences(policy) -> None:
    lin = linearize_policy(policy, dt=DT, torque_limit=LIMIT)
    assert lin.controller.order == 0 and not lin.saturated
    np.testing.assert_allclose(lin.controller.Dc[0], _fd_gain(policy), rtol=2e-2, atol=2e-4)
    u0 = LIMIT * float(policy.predict(np.zeros(5, np.float32))[0][0])
    assert lin.equilibrium_torque == pytest.approx(u0, abs=1e-6)


def test_unknown_layouts_are_refused(policy) -> None:
    saved = dict(policy.metadata)
    try:
        policy.metadata["env_kwargs"] = {"history": 3}
        with pytest.raises(LayoutError, match="history"):
            linearize_policy(policy, dt=DT, torque_limit=LIMIT)
        policy.metadata["env_kwargs"] = {"privileged": True}
        with pytest.raises(LayoutError, match="privileged"):
            linearize_policy(policy, dt=DT, torque_limit=LIMIT)
    finally:
        policy.metadata.clear()
        policy.metadata.update(saved)


def test_residual_adds_the_base_controller(tmp_path, kit) -> None:
    run = train(kit.tiny_config("ppo", tmp_path / "res", residual="hinf"))
    policy = load_policy(run)
    lin = linearize_policy(policy, dt=DT, torque_limit=LIMIT)
    ctrl = lin.controller
    assert ctrl.order == 2  # the compensator states of (16)
    # Small observations from rest: the realization's torque is the policy's, to first order.
    rng = np.random.default_rng(0)
    obs = 1e-4 * rng.standard_normal((30, 5)).astype(np.float32)
    obs[:, 4] = 0.0
    obs[0] = 0.0
    policy.reset()
    xi = np.zeros(2)
    for o in obs:
        u, xi = ctrl.torque(xi, o)
        got = LIMIT * float(policy.predict(o)[0][0])
        assert got - lin.equilibrium_torque == pytest.approx(float(u[0]), abs=2e-6)
