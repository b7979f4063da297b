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


def _fd_gain(policy, h: float = 1e-4) -> np.ndarray:
    # Small steps: the ReLU networks are piecewise linear, with kinks ~1e-3 away.
    out = np.zeros(4)
    for i in range(4):
        plus, minus = np.zeros(5, np.float32), np.zeros(5, np.float32)
        plus[i], minus[i] = h, -h
        out[i] = (policy.predict(plus)[0][0] - policy.predict(minus)[0][0]) / (2 * h)
    return LIMIT * out


def test_gain_matches_finite_differences(policy) -> None:
    lin = linearize_policy(policy, dt=DT, torque_limit=LIMIT)
    assert lin.controller.order == 0 and not lin.saturated
    np.testing.assert_allclose(lin.controller.Dc[0], _fd_gain(policy), rtol=2e-2, atol=5e-4)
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


def test_history_controller_matches_its_formula() -> None:
    from agents.linearize import _history_controller

    k = 3
    rng = np.random.default_rng(2)
    J = rng.standard_normal(5 * k + k)
    ctrl = _history_controller(J, k, DT, "h")
    assert ctrl.order == 4 * (k - 1) + k
    obs = rng.standard_normal((12, 5))
    obs[:, 4] = 0.0
    past_o = [np.zeros(5)] * k  # from rest
    past_u = [0.0] * k
    xi = np.zeros(ctrl.order)
    for o in obs:
        u, xi = ctrl.torque(xi, o)
        window = [o, *past_o[: k - 1]]
        want = sum(J[5 * j : 5 * j + 4] @ window[j][:4] for j in range(k))
        want += sum(J[5 * k + j] * past_u[j] for j in range(k))
        assert float(u[0]) == pytest.approx(want, rel=1e-12, abs=1e-12)
        past_o = [o, *past_o[:-1]]
        past_u = [want, *past_u[:-1]]


def test_history_and_mask_runs(tmp_path, kit) -> None:
    config = kit.tiny_config(
        "ppo", tmp_path / "hist", env_kwargs={"history": 2, "mask_theta1": True}
    )
    run = train(config)
    # load_policy does not take history runs yet (issue 10): assemble the policy directly.
    import json
    import pickle

    from stable_baselines3 import PPO

    from agents.policy import LoadedPolicy

    with open(run / "vecnormalize.pkl", "rb") as f:
        normalizer = pickle.load(f)
    meta = json.loads((run / "metadata.json").read_text())
    policy = LoadedPolicy(PPO.load(run / "model.zip", device="cpu"), normalizer, None, meta, run)
    lin = linearize_policy(policy, dt=DT, torque_limit=LIMIT)
    assert lin.gain[0] == 0.0 and lin.controller.Dc[0, 0] == 0.0  # θ1 masked
    assert lin.controller.order == 4 + 2

    # The current-observation gain equals finite differences of the network on its input.
    def act(v):
        return float(policy.model.predict(policy.normalize(v[None]), deterministic=True)[0][0, 0])

    for i in (1, 2, 3):
        e = np.zeros(12, np.float32)
        e[i] = 1e-4
        fd = LIMIT * (act(e) - act(-e)) / (2 * float(e[i]))
        assert lin.controller.Dc[0, i] == pytest.approx(fd, rel=2e-2, abs=5e-4)
