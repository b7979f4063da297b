"""A residual on issue 23's swingup: its lqg-catch filter inside the wrapper (issue 24, item 4)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.residual import (
    EpisodeLimitBase,
    FilteredBase,
    ResidualVecEnv,
    feed_applied,
    make_residual,
)
from agents.vec_env import FurutaSB3VecEnv
from baselines.swingup import SwingUpController
from furuta_gym.batch import S_TLIM

N = 2
#: FurutaSwingUp-v0 with the catch's design delay (1 step) and noise on both channels
SWING = {"measurement_delay": 1, "angle_noise_std": 0.001, "torque_noise_std": 0.01}


def _base() -> FilteredBase:
    base = make_residual("swingup", dt=0.01, torque_limit=0.2)
    assert isinstance(base, FilteredBase) and isinstance(base.controller, SwingUpController)
    return base


def test_zero_residual_is_the_swingup_alone_bit_for_bit_along_an_episode():
    """A whole 10 s swing-up episode (1000 steps: pumping, the switch, the catch's filter
    holding it) and the next episode's start: the wrapper with a zero policy and the
    swing-up alone agree bit for bit, filter state included."""
    wrapped = ResidualVecEnv(
        FurutaSB3VecEnv("FurutaSwingUp-v0", N, env_kwargs=SWING, seed=5), _base()
    )
    plain = FurutaSB3VecEnv("FurutaSwingUp-v0", N, env_kwargs=SWING, seed=5)
    alone = SwingUpController(dt=0.01, torque_limit=0.2)
    inner = wrapped.controller.controller
    obs_w, obs_p = wrapped.reset(), plain.reset()
    starts = np.ones(N, dtype=bool)
    zero = np.zeros((N, 1), dtype=np.float32)
    caught = np.zeros(N, dtype=bool)
    ends = 0
    for _ in range(1100):
        action, _ = alone.predict(obs_p, episode_start=starts)
        obs_w, r_w, d_w, _ = wrapped.step(zero)
        obs_p, r_p, d_p, _ = plain.step(action)
        np.testing.assert_array_equal(obs_w, obs_p)
        np.testing.assert_array_equal(r_w, r_p)
        np.testing.assert_array_equal(d_w, d_p)
        np.testing.assert_array_equal(inner.xi, alone.xi)
        np.testing.assert_array_equal(inner.catching, alone.catching)
        caught |= alone.catching
        ends += int(d_p.sum())
        assert np.all(np.abs(obs_p[d_p, 1]) > 3.0)  # a new episode starts hanging
        starts = d_p
    assert caught.all() and ends == N  # both rows swung up and caught, then a new episode


def test_the_catch_filter_is_fed_the_action_applied_on_the_catching_rows_only():
    """Under a residual, the catch's filter prediction follows the true state as the base
    alone tracks it (fed the torque applied); a copy told only its own torque is worse; the
    rows not catching are left alone."""
    base = _base()
    venv = FurutaSB3VecEnv(
        "FurutaSwingUp-v0", 1, env_kwargs={"measurement_delay": 1}, seed=2, info_keys=("state",)
    )
    wrapped = ResidualVecEnv(venv, base)
    blind = SwingUpController(dt=0.01, torque_limit=0.2)
    obs = wrapped.reset()
    starts = np.ones(1, dtype=bool)
    err_fed, err_blind = [], []
    for k in range(990):  # (the episode ends at 1000 steps)
        blind.predict(obs, episode_start=starts)
        starts = np.zeros(1, dtype=bool)
        catching = bool(base.controller.catching[0]) if base.controller.catching.size else False
        # a ±0.05 square wave once caught (a small push the catch can hold against)
        residual = np.full((1, 1), (0.05 if (k // 25) % 2 else -0.05) * catching, np.float32)
        obs, _, done, infos = wrapped.step(residual)
        assert not done.any()
        both = base.controller.catching[0] and blind.catching[0]
        if both and k > 600:  # caught (the nominal swing-up is up by ~4 s), the filter settled
            true = np.asarray(infos[0]["state"])  # [θ1, θ̇1, θ2, θ̇2] at the next step
            for xi, errors in ((base.controller.xi[0, :4], err_fed), (blind.xi[0, :4], err_blind)):
                e = xi - true
                e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi  # θ2 upright is 2πk
                errors.append(np.abs(e))
    assert len(err_fed) > 300
    fed, blind_err = np.array(err_fed), np.array(err_blind)
    assert np.all(fed.max(axis=0) < [2e-3, 0.06, 2e-3, 0.04])  # measured 0.8e-3 0.033 0.6e-3 0.022
    assert np.all(fed.mean(axis=0) < 0.6 * blind_err.mean(axis=0))  # measured 0.46-0.50×
    assert fed[:, 1].mean() < 0.3 * blind_err[:, 1].mean()  # the disk's rate: 0.22×


def test_applied_leaves_the_rows_that_are_not_catching_alone():
    base = _base()
    obs = np.zeros((2, 7), dtype=np.float32)
    obs[:, 1] = [0.05, 3.0]  # row 0 near upright (catches), row 1 hanging (pumps)
    obs[:, 6] = np.cos(obs[:, 1])
    obs[:, 5] = np.sin(obs[:, 1])
    action, _ = base.predict(obs)
    np.testing.assert_array_equal(base.controller.catching, [True, False])
    before = base.controller.xi.copy()
    base.applied(action, np.clip(action + 0.3, -1, 1))
    after = base.controller.xi
    assert not np.array_equal(after[0], before[0])
    np.testing.assert_array_equal(after[1], before[1])
    np.testing.assert_allclose(after[0] - before[0], 0.2 * 0.3 * base.torque_input[:, 0], rtol=1e-6)


def test_the_per_episode_limit_base_is_each_row_built_with_its_limit_bit_for_bit():
    """EpisodeLimitBase (one batched swing-up told the rows' drawn limits) against one
    swing-up per row built with that row's limit, under a random residual, across episode
    ends (new limits): the same actions and filter states, bit for bit."""
    venv = FurutaSB3VecEnv(
        "FurutaSwingUp-v0", 3, env_kwargs={"torque_limit_range": [0.1, 0.3]}, seed=8, info_keys=()
    )
    sens = venv.venv.batch.sens
    base = EpisodeLimitBase("swingup", dt=0.01, limits=lambda: sens[:, S_TLIM])
    obs = venv.reset()
    rows: list = [None] * 3
    starts = np.ones(3, dtype=bool)
    rng = np.random.default_rng(0)
    limits_seen = set()
    caught = 0
    for _ in range(1100):
        batched, _ = base.predict(obs, episode_start=starts)
        expected = []
        for i in range(3):
            if starts[i]:
                rows[i] = make_residual("swingup", dt=0.01, torque_limit=float(sens[i, S_TLIM]))
            a, _ = rows[i].predict(obs[i : i + 1], episode_start=starts[i : i + 1])
            expected.append(a)
        np.testing.assert_array_equal(batched, np.vstack(expected))
        residual = rng.normal(0.0, 0.2, (3, 1)).astype(np.float32)
        applied = np.clip(residual + batched, -1.0, 1.0)
        feed_applied(base, batched, applied)
        for i in range(3):
            rows[i].applied(batched[i : i + 1], applied[i : i + 1])
            catching = rows[i].controller.catching[0]
            assert base.base.controller.catching[i] == catching
            if catching:  # (the filter state of a row not catching is unused, set at the switch)
                np.testing.assert_array_equal(base.base.controller.xi[i], rows[i].controller.xi[0])
                caught += 1
        limits_seen.update(sens[:, S_TLIM].tolist())
        obs, _, starts, _ = venv.step(applied)
    assert len(limits_seen) == 6  # two episodes of three rows
    assert caught > 100
    with pytest.raises(ValueError, match="supported on swingup"):
        EpisodeLimitBase("lqg", dt=0.01, limits=lambda: sens[:, S_TLIM])


def test_swingup_pump_gates_the_residual_off_while_catching():
    """--residual swingup-pump: the env gets base + residual while the swing-up pumps and the
    base alone while it catches, so near upright the lqg-catch runs as alone: a swing-up fed
    only the observations (never told the residual) gives the wrapper's base actions bit for
    bit under a random residual."""
    from agents.bases import RESIDUALS, STATEFUL_RESIDUALS, SWINGUP_RESIDUALS
    from furuta_gym.batch import F_T1

    assert "swingup-pump" in RESIDUALS and "swingup-pump" in SWINGUP_RESIDUALS
    assert "swingup-pump" in STATEFUL_RESIDUALS
    venv = FurutaSB3VecEnv(
        "FurutaSwingUp-v0", N, env_kwargs={"measurement_delay": 1}, seed=5, info_keys=()
    )
    gated = make_residual("swingup-pump", dt=0.01, torque_limit=0.2)
    assert isinstance(gated, FilteredBase) and gated.gated and gated.name == "swingup-pump"
    wrapped = ResidualVecEnv(venv, gated)
    alone = SwingUpController(dt=0.01, torque_limit=0.2)
    obs = wrapped.reset()
    starts = np.ones(N, dtype=bool)
    rng = np.random.default_rng(4)
    pumped = caught = 0
    for _ in range(900):
        residual = rng.normal(0.0, 0.1, (N, 1)).astype(np.float32)
        base, _ = alone.predict(obs, episode_start=starts)
        catching = alone.catching.copy()
        expected = np.clip(np.where(catching[:, None], 0.0, residual) + base, -1, 1)
        obs, _, starts, _ = wrapped.step(residual)
        applied = venv.venv.batch.fs[:, F_T1]  # N·m, the torque of this step
        np.testing.assert_array_equal(applied, (0.2 * expected[:, 0].astype(np.float64)))
        np.testing.assert_array_equal(gated.controller.catching, catching)
        caught += int(catching.sum())
        pumped += int((~catching).sum())
    assert caught > 200 and pumped > 200
    ones = np.ones((N, 1), np.float32)
    np.testing.assert_array_equal(gated.gate(ones)[:, 0], ~gated.controller.catching)


def test_training_with_torque_limit_range_tells_each_rows_base_its_limit(tmp_path, kit):
    """furuta train's env for a swingup residual with torque_limit_range: the base is an
    EpisodeLimitBase reading the training batch's drawn limits; the run trains, evaluates
    periodically (at the run's own limit) and loads as the swingup base; the dummy vec_env
    is refused (it has no batch to read the limits from)."""
    from agents import load_policy, train
    from agents.errors import ConfigError
    from agents.train import _make_env, _plan

    options = {"torque_limit_range": [0.1, 0.3]}
    config = kit.tiny_config(
        "ppo", tmp_path / "up", env_id="FurutaSwingUp-v0", residual="swingup", env_kwargs=options
    )
    env, _ = _make_env(_plan(config))
    wrapper = env.venv if hasattr(env, "venv") and isinstance(env.venv, ResidualVecEnv) else env
    assert isinstance(wrapper, ResidualVecEnv)
    base = wrapper.controller
    assert isinstance(base, EpisodeLimitBase)
    env.reset()
    env.step(np.zeros((2, 1), dtype=np.float32))
    drawn = wrapper.venv.venv.batch.sens[:, S_TLIM]
    assert np.all((0.1 <= drawn) & (drawn <= 0.3))
    np.testing.assert_array_equal(base.torque_limit, drawn)
    env.close()
    with pytest.raises(ConfigError, match="native vec_env"):
        _make_env(
            _plan(
                kit.tiny_config(
                    "ppo",
                    tmp_path / "dummy",
                    env_id="FurutaSwingUp-v0",
                    residual="swingup",
                    env_kwargs=options,
                    vec_env="dummy",
                )
            )
        )
    run_dir = train(
        kit.tiny_config(
            "ppo",
            tmp_path / "run",
            env_id="FurutaSwingUp-v0",
            residual="swingup",
            env_kwargs=options,
            eval_freq=256,
        )
    )
    policy = load_policy(run_dir)
    assert policy.metadata["env_kwargs"]["torque_limit_range"] == [0.1, 0.3]
    assert isinstance(policy.residual, FilteredBase) and policy.residual.torque_limit == 0.2
