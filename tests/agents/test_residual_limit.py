"""limit_observation (the network is told the torque limit its base is told) and residual_scale
(the residual bounded) on a residual run (issue 24, item 4)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.residual import EpisodeLimitBase, ResidualVecEnv, limit_column, make_residual
from furuta_gym.batch import S_TLIM

RANGE = {"torque_limit_range": [0.1, 0.3]}
TINY = {"ppo": {"n_steps": 32, "batch_size": 32, "n_epochs": 2}}  # (conftest.TINY["ppo"])


def test_limit_column_is_the_limit_over_the_runs_own():
    np.testing.assert_array_equal(
        limit_column(np.array([0.1, 0.2, 0.3]), 0.2, 3),
        np.array([[0.5], [1.0], [1.5]], dtype=np.float32),
    )
    np.testing.assert_array_equal(limit_column(0.15, 0.2, 2), np.full((2, 1), 0.75, np.float32))
    for bad in (np.array([0.1, np.nan]), np.array([0.1, 0.0])):
        with pytest.raises(ValueError, match="finite and positive"):
            limit_column(bad, 0.2, 2)
    with pytest.raises(ValueError, match="finite and positive"):
        limit_column(0.1, 0.0, 1)


def _wrapper(env):
    inner = env.venv if hasattr(env, "venv") and isinstance(env.venv, ResidualVecEnv) else env
    assert isinstance(inner, ResidualVecEnv)
    return inner


def test_training_obs_carry_each_rows_drawn_limit_and_terminal_obs_their_episodes(tmp_path, kit):
    """In training the column is each row's drawn limit over the run's 0.2 N·m, the limit
    that row's base is told; an ended episode's terminal observation keeps its own limit
    while the next episode's first observation has the new draw."""
    from agents.train import _make_env, _plan

    config = kit.tiny_config(
        "ppo",
        tmp_path / "up",
        env_id="FurutaSwingUp-v0",
        residual="swingup",
        env_kwargs=RANGE,
        overrides={**TINY["ppo"], "limit_observation": True, "normalize": False},
    )
    env, normalizer = _make_env(_plan(config))
    assert normalizer is None
    wrapper = _wrapper(env)
    assert isinstance(wrapper.controller, EpisodeLimitBase)
    assert env.observation_space.shape == (wrapper.venv.observation_space.shape[0] + 1,)
    sens = wrapper.venv.venv.batch.sens
    obs = env.reset()
    np.testing.assert_array_equal(obs[:, -1], (sens[:, S_TLIM] / 0.2).astype(np.float32))
    ended = 0
    for _ in range(1200):  # past the 10 s episodes (and any cable hit)
        before = sens[:, S_TLIM].copy()
        obs, _, dones, infos = env.step(np.full((2, 1), 0.5, dtype=np.float32))
        told = wrapper.controller.torque_limit  # what each row's base was told this step
        np.testing.assert_array_equal(before, told)
        np.testing.assert_array_equal(obs[:, -1], (sens[:, S_TLIM] / 0.2).astype(np.float32))
        for i in np.flatnonzero(dones):
            last = infos[i]["terminal_observation"]
            assert last.shape == env.observation_space.shape
            assert last[-1] == np.float32(before[i] / 0.2)
            assert sens[i, S_TLIM] != before[i]  # a new draw for the new episode
            ended += 1
    assert ended >= 2
    env.close()


def test_a_run_told_its_limit_sees_at_evaluation_the_limit_its_base_is_given(tmp_path, kit):
    """The trained run records the option, loads with one more network input, and at an env
    with another torque limit shows the network that limit over the run's (as the training
    wrapper computes it, bit for bit); the option needs a residual, and is a boolean."""
    from agents import load_policy, train
    from agents.errors import ConfigError, HyperparamError
    from agents.hyperparams import resolve
    from agents.onnx_export import ExportError, export_onnx
    from agents.policy import LoadedPolicy, limit_nominal

    overrides = {**TINY["ppo"], "limit_observation": True, "residual_scale": 0.5}
    run_dir = train(
        kit.tiny_config(
            "ppo",
            tmp_path / "run",
            env_id="FurutaSwingUp-v0",
            residual="swingup",
            env_kwargs=RANGE,
            overrides=overrides,
            eval_freq=256,  # the periodic evaluation plays the live network, told 0.2 N·m
        )
    )
    plain = load_policy(run_dir)
    assert limit_nominal(plain.metadata) == 0.2 and plain.limit_nominal == 0.2
    env = gym.make("FurutaSwingUp-v0", torque_limit=0.1)
    with pytest.warns(UserWarning, match="torque_limit"):
        policy = load_policy(run_dir, env)
    assert policy.residual is not None and policy.residual.torque_limit == 0.1
    seen: list[np.ndarray] = []
    normalize = policy.normalize
    policy.normalize = lambda o: seen.append(np.array(o)) or normalize(o)
    obs, _ = env.reset(seed=5)
    policy.reset()
    action, _ = policy.predict(obs)
    assert seen[0].shape == (1, policy.model.observation_space.shape[0])
    assert seen[0][0, -1] == limit_column(0.1, 0.2, 1)[0, 0] == np.float32(0.5)
    # the network's part is the model on that input, the base's added and clipped
    base = make_residual("swingup", dt=0.01, torque_limit=0.1)
    b, _ = base.predict(obs[None])
    net, _ = policy.model.predict(normalize(seen[0]), deterministic=True)
    assert policy.residual_scale == 0.5
    half = np.float32(0.5) * np.asarray(net, dtype=np.float32)
    np.testing.assert_array_equal(action, np.clip(half + b, -1, 1)[0].astype(np.float32))
    with pytest.raises(ExportError, match="limit_observation and residual_scale"):
        export_onnx(policy, tmp_path / "policy.onnx", metadata={})
    env.close()
    with pytest.raises(ValueError, match="no base"):
        LoadedPolicy(policy.model, None, None, dict(policy.metadata))
    with pytest.raises(ConfigError, match="limit_observation needs --residual"):
        train(kit.tiny_config("ppo", tmp_path / "plain", overrides=overrides))
    with pytest.raises(ConfigError, match="residual_scale needs --residual"):
        train(
            kit.tiny_config(
                "ppo", tmp_path / "plain", overrides={**TINY["ppo"], "residual_scale": 0.5}
            )
        )
    for bad in (0, 1.5, True, "0.5"):
        with pytest.raises(HyperparamError, match=r"residual_scale must be a number in \(0, 1\]"):
            resolve("ppo", "FurutaHold-v0", overrides={"residual_scale": bad})
    with pytest.raises(HyperparamError, match="limit_observation must be true or false"):
        train(
            kit.tiny_config(
                "ppo",
                tmp_path / "bad",
                residual="lqr",
                overrides={**TINY["ppo"], "limit_observation": "yes"},
            )
        )


def test_the_wrapper_scales_the_policys_action_before_adding_the_bases():
    """residual_scale s: the env gets clip(s·a_policy + a_base), the base the same."""
    from agents.vec_env import FurutaSB3VecEnv

    venv = FurutaSB3VecEnv("FurutaHold-v0", 3, seed=11)
    base = make_residual("lqr", dt=0.01, torque_limit=0.2)
    wrapper = ResidualVecEnv(venv, base, scale=0.25)
    sent: list[np.ndarray] = []
    step_async = venv.step_async
    venv.step_async = lambda a: sent.append(np.array(a)) or step_async(a)
    obs = wrapper.reset()
    twin = make_residual("lqr", dt=0.01, torque_limit=0.2)
    starts = np.ones(3, dtype=bool)
    policy = np.array([[1.0], [-1.0], [0.4]], dtype=np.float32)
    for _ in range(5):
        expect, _ = twin.predict(obs, episode_start=starts)
        starts = np.zeros(3, dtype=bool)
        obs, _, dones, _ = wrapper.step(policy)
        starts |= dones
        np.testing.assert_array_equal(
            sent[-1], np.clip(np.float32(0.25) * policy + expect, -1.0, 1.0)
        )
    wrapper.close()


def test_the_wrapper_refuses_limits_without_the_runs_own_limit():
    from agents.vec_env import FurutaSB3VecEnv

    venv = FurutaSB3VecEnv("FurutaHold-v0", 2, seed=0)
    base = make_residual("lqr", dt=0.01, torque_limit=0.2)
    with pytest.raises(ValueError, match="nominal_limit"):
        ResidualVecEnv(venv, base, limits=lambda: np.full(2, 0.2))
    venv.close()
