"""Residuals on the stateful bases lqg and lqg-track: the filter inside the wrapper (issue 24)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents import load_policy, train
from agents.bases import RESIDUALS, STATEFUL_RESIDUALS, SWINGUP_RESIDUALS
from agents.residual import FilteredBase, ResidualVecEnv, make_residual
from agents.vec_env import FurutaSB3VecEnv
from baselines.lqg import LQGController
from baselines.lqg_track import LQGTrackController

N = 2
#: the stateful bases of the holding envs (swingup's: tests/agents/test_residual_swingup.py)
HOLDING = tuple(name for name in STATEFUL_RESIDUALS if name not in SWINGUP_RESIDUALS)
#: FurutaNav-v0 with the operator, a 2-step measurement delay (lqg's design delay), noise
NAV = {"measurement_delay": 2, "angle_noise_std": 0.001, "torque_noise_std": 0.01}


def _base(name: str):
    return make_residual(name, dt=0.01, torque_limit=0.2)


def test_the_stateful_bases_are_residual_choices():
    assert set(STATEFUL_RESIDUALS) <= set(RESIDUALS)
    assert isinstance(_base("lqg").controller, LQGController)
    assert isinstance(_base("lqg-track").controller, LQGTrackController)
    assert HOLDING == ("lqg", "lqg-track")
    assert all(isinstance(_base(name), FilteredBase) for name in STATEFUL_RESIDUALS)


@pytest.mark.parametrize("name", HOLDING)
def test_zero_residual_is_the_base_alone_bit_for_bit_along_an_episode(name):
    """A whole FurutaNav-v0 episode (2000 steps, the operator's commands) and the next one's
    start: the wrapper with a zero policy and the base alone agree bit for bit."""
    wrapped = ResidualVecEnv(
        FurutaSB3VecEnv("FurutaNav-v0", N, env_kwargs=NAV, seed=4), _base(name)
    )
    plain = FurutaSB3VecEnv("FurutaNav-v0", N, env_kwargs=NAV, seed=4)
    alone = _base(name).controller  # the baseline itself, no wrapper
    obs_w, obs_p = wrapped.reset(), plain.reset()
    starts = np.ones(N, dtype=bool)
    zero = np.zeros((N, 1), dtype=np.float32)
    commands = set()
    for _ in range(2050):
        action, _ = alone.predict(obs_p, episode_start=starts)
        obs_w, r_w, d_w, _ = wrapped.step(zero)
        obs_p, r_p, d_p, _ = plain.step(action)
        np.testing.assert_array_equal(obs_w, obs_p)
        np.testing.assert_array_equal(r_w, r_p)
        np.testing.assert_array_equal(d_w, d_p)
        np.testing.assert_array_equal(wrapped.controller.controller.xi, alone.xi)
        commands.update(obs_p[:, 4].tolist())
        starts = d_p
    assert commands == {-1.0, 0.0, 1.0}  # the operator pressed both ways
    assert wrapped.controller.controller.xi.any()


@pytest.mark.parametrize("name", HOLDING)
def test_the_filter_is_fed_the_action_applied(name):
    """Under a residual of ±0.1 (a square wave), on the nominal plant with lqg's design delay,
    the filter's prediction of the true state stays right (within a few encoder counts and
    0.03 rad/s); a copy of the base fed the same readings but told only its own torque is
    off by ten times more."""
    kwargs = {"measurement_delay": 2, "commands": "none"}
    venv = FurutaSB3VecEnv("FurutaHold-v0", 1, env_kwargs=kwargs, seed=2, info_keys=("state",))
    wrapped = ResidualVecEnv(venv, _base(name))
    blind = _base(name).controller
    obs = wrapped.reset()
    starts = np.ones(1, dtype=bool)
    err_fed, err_blind = [], []
    for k in range(300):
        blind.predict(obs, episode_start=starts)
        starts = np.zeros(1, dtype=bool)
        residual = np.full((1, 1), 0.1 if (k // 25) % 2 else -0.1, dtype=np.float32)
        obs, _, done, infos = wrapped.step(residual)
        assert not done.any()
        if k > 20:  # past the filter's start
            true = np.asarray(infos[0]["state"])  # [θ1, θ̇1, θ2, θ̇2] at the next step
            err_fed.append(np.abs(wrapped.controller.controller.xi[0, :4] - true))
            err_blind.append(np.abs(blind.xi[0, :4] - true))
    fed, blind_err = np.array(err_fed), np.array(err_blind)
    assert np.all(fed.max(axis=0) < [2e-3, 0.05, 2e-3, 0.03])
    assert np.all(fed.mean(axis=0) < 0.2 * blind_err.mean(axis=0))


@pytest.mark.parametrize("name", HOLDING)
def test_reset_and_episode_start_clear_the_filter(name):
    base = _base(name)
    rng = np.random.default_rng(1)
    obs = np.column_stack([rng.normal(0, 0.05, (3, 4)), [1.0, 0.0, -1.0]]).astype(np.float32)
    first, _ = base.predict(obs)
    base.applied(first, np.clip(first + 0.3, -1, 1))
    for _ in range(5):
        a, _ = base.predict(obs * 1.1)
        base.applied(a, np.clip(a - 0.2, -1, 1))
    continued, _ = base.predict(obs)
    base.reset()
    fresh, _ = base.predict(obs)
    np.testing.assert_array_equal(fresh, first)
    assert not np.array_equal(continued, first)
    # episode_start clears one row only
    base.applied(fresh, np.clip(fresh + 0.3, -1, 1))
    again, _ = base.predict(obs, episode_start=np.array([True, False, False]))
    assert again[0] == first[0] and again[1] != first[1]


def test_a_saved_lqg_track_residual_loads_with_its_filter_fed_and_refuses_onnx(
    tmp_path, kit, capsys
):
    """The saved run loads as lqg-track + the network, the filter fed the applied action;
    furuta export-policy refuses it with one line naming why."""
    from agents.onnx_export import ExportError, policy_graph

    options = {"mask_theta1": True, "history": 2}
    run_dir = train(
        kit.tiny_config(
            "ppo",
            tmp_path / "lt",
            env_id="FurutaNav-v0",
            residual="lqg-track",
            env_kwargs={**options, "reward_weights": "tracking"},
        )
    )
    meta = json.loads((run_dir / "metadata.json").read_text())
    assert meta["residual"] == "lqg-track"
    policy = load_policy(run_dir)
    assert isinstance(policy.residual, FilteredBase)
    reference = _base("lqg-track")
    env = FurutaSB3VecEnv("FurutaNav-v0", N, env_kwargs=NAV, seed=9)
    obs = env.reset()
    policy.reset()
    starts = np.ones(N, dtype=bool)
    differs = 0.0
    for _ in range(60):
        action, _ = policy.predict(obs, episode_start=starts)
        base, _ = reference.predict(obs, episode_start=starts)
        reference.applied(base, action)
        np.testing.assert_array_equal(policy.residual.controller.xi, reference.controller.xi)
        differs = max(differs, float(np.max(np.abs(action - base))))
        obs, _, starts, _ = env.step(action)
    assert differs > 0  # the residual is not zero, so the filter was corrected
    with pytest.raises(ExportError, match="Kalman filter"):
        policy_graph(policy)
    pytest.importorskip("onnx")
    from experiments.cli import main

    out = tmp_path / "lt.onnx"
    assert main(["export-policy", str(run_dir), "--onnx", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot export a residual on lqg-track" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("name", HOLDING)
def test_the_linearization_feeds_the_residual_torque_to_the_filter(name):
    """agents.linearize's sum of an agent's gain and a stateful base is the pair as the
    wrapper runs it: the base's filter is fed the agent's torque too (unsaturated)."""
    from agents.linearize import _parallel
    from baselines.loop import DiscreteController

    base = _base(name)
    J = np.array([[0.002, -0.05, 0.004, -0.003]])  # N·m per unit of [θ1, θ2, θ̇1, θ̇2]
    agent = DiscreteController.static(J, 0.01, "agent")
    pair = _parallel(agent, base.discrete_realization(), "pair", base.torque_input)
    rng = np.random.default_rng(3)
    obs = np.column_stack([rng.normal(0, 1e-3, (40, 4)), np.zeros(40)]).astype(np.float32)
    xi = None
    for o in obs:
        a_base, _ = base.predict(o[None, :])
        assert abs(float(a_base[0, 0])) < 1.0  # linear: no clipping
        o4 = o[:4].astype(np.float64)
        u_agent = float((J @ o4)[0])
        applied = a_base + np.float32(u_agent / base.torque_limit)
        base.applied(a_base, applied)
        if xi is None:  # the base starts at rest on its first reading; so does the pair here
            xi = base.controller._rest @ o4
        u_pair = float((pair.Cc @ xi + pair.Dc @ o4)[0])
        # (the applied action is float32: 1e-8 N·m of rounding)
        np.testing.assert_allclose(u_pair, base.torque_limit * float(applied[0, 0]), atol=1e-7)
        xi = pair.Ac @ xi + pair.Bc @ o4
        np.testing.assert_allclose(xi, base.controller.xi[0], rtol=0, atol=1e-6)
