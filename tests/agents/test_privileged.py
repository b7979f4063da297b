"""The privileged (asymmetric) critic: features, training env, policy, saved actor."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from agents import load_policy, train
from agents.errors import HyperparamError
from agents.hyperparams import resolve
from agents.privileged import (
    PRIVILEGED_FEATURES,
    PrivilegedActorCriticPolicy,
    PrivilegedVecEnv,
    deployable,
    privileged_features,
)
from agents.residual import ResidualVecEnv, make_residual
from agents.vec_env import FurutaSB3VecEnv

K = len(PRIVILEGED_FEATURES)
OPTIONS = {"mask_theta1": True, "history": 2, "reward_weights": "tracking"}


def test_features_wrap_the_tracking_error_and_read_the_true_state():
    state = np.array([[3.0, 0.5, 0.01, -0.2], [0.4, -1.0, 6.3, 2.0]])
    target = np.array([-3.0, np.nan])
    w = np.array([0.004, 0.0])
    f = privileged_features(state, target, w, track_scale=math.pi / 4)
    assert f.shape == (2, K) and f.dtype == np.float32
    # 3 − (−3) = 6 rad wraps to 6 − 2π; no target: 0
    assert f[0, 0] == pytest.approx((6.0 - 2 * math.pi) / (math.pi / 4), rel=1e-6)
    assert f[1, 0] == 0.0
    np.testing.assert_allclose(f[:, 1:3], state[:, :2], rtol=1e-6)
    assert f[1, 3] == pytest.approx(6.3 - 2 * math.pi, rel=1e-5)  # θ2 wrapped
    np.testing.assert_allclose(f[:, 4], state[:, 3], rtol=1e-6)
    np.testing.assert_allclose(f[:, 5], w, rtol=1e-6)


def _envs(n=3, steps=25):
    kwargs = {**OPTIONS, "max_episode_steps": steps}
    native = FurutaSB3VecEnv("FurutaNav-v0", n, env_kwargs=kwargs, seed=4, info_keys=())
    base = make_residual("lqg-track", dt=0.01, torque_limit=0.2)
    env = PrivilegedVecEnv(ResidualVecEnv(native, base, native.venv.batch.obs.copy), native)
    # the same envs, unwrapped by the features, with every info key (the true last states)
    plain_native = FurutaSB3VecEnv("FurutaNav-v0", n, env_kwargs=kwargs, seed=4)
    plain = ResidualVecEnv(
        plain_native,
        make_residual("lqg-track", dt=0.01, torque_limit=0.2),
        plain_native.venv.batch.obs.copy,
    )
    return env, plain


def test_training_env_appends_the_features_and_leaves_the_rest_bit_for_bit():
    env, plain = _envs()
    size = plain.observation_space.shape[0]
    assert env.observation_space.shape == (size + K,)
    obs, ref = env.reset(), plain.reset()
    np.testing.assert_array_equal(obs[:, :size], ref)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(60):  # two episode ends per env: the terminal observations
        action = rng.normal(0.0, 0.02, (3, 1)).astype(np.float32)
        obs, r, d, infos = env.step(action)
        ref, r_ref, d_ref, infos_ref = plain.step(action)
        np.testing.assert_array_equal(obs[:, :size], ref)
        np.testing.assert_array_equal(r, r_ref)
        np.testing.assert_array_equal(d, d_ref)
        batch = plain.venv.venv.batch
        now = privileged_features(batch.x, batch.target, batch.w, math.pi / 4)
        np.testing.assert_array_equal(obs[:, size:], now)
        for info, info_ref in zip(infos, infos_ref, strict=True):
            if "terminal_observation" not in info:
                continue
            ended += 1
            assert "state" not in info and "target" not in info and "w" not in info
            target = np.nan if info_ref["target"] is None else info_ref["target"]
            last = privileged_features(info_ref["state"], target, info_ref["w"], math.pi / 4)
            np.testing.assert_array_equal(info["terminal_observation"][size:], last[0])
            np.testing.assert_array_equal(
                info["terminal_observation"][:size], info_ref["terminal_observation"]
            )
    assert ended == 6
    assert np.any(obs[:, size] != 0.0)  # the operator's targets are there


def _policy(size=12):
    from gymnasium import spaces

    space = spaces.Box(-np.inf, np.inf, (size + K,), dtype=np.float32)
    action = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
    torch.manual_seed(0)
    return PrivilegedActorCriticPolicy(
        space, action, lambda _: 3e-4, net_arch=[16, 16], n_privileged=K
    )


def test_actor_ignores_the_privileged_inputs_and_the_critic_reads_them():
    policy, size = _policy(), 12
    with torch.no_grad():  # an actor whose output layer is not ~0 (SB3 initializes it small)
        policy.action_net.weight.mul_(100.0)
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(32, size + K)).astype(np.float32)
    zero = obs.copy()
    zero[:, size:] = 0.0
    with torch.no_grad():
        a_rand = policy.get_distribution(torch.as_tensor(obs)).distribution.mean
        a_zero = policy.get_distribution(torch.as_tensor(zero)).distribution.mean
        v_rand = policy.predict_values(torch.as_tensor(obs))
        v_zero = policy.predict_values(torch.as_tensor(zero))
    assert torch.equal(a_rand, a_zero)
    assert a_rand.abs().max() > 1e-3
    assert not torch.equal(v_rand, v_zero)
    # the actor's first layer has the standard observation's width, the critic's the whole
    assert policy.mlp_extractor.policy_net[0].in_features == size
    assert policy.mlp_extractor.value_net[0].in_features == size + K

    view = policy.actor_view()
    assert view.observation_space.shape == (size,)
    with torch.no_grad():
        a_view = view.get_distribution(torch.as_tensor(obs[:, :size])).distribution.mean
        v_view = view.predict_values(torch.as_tensor(obs[:, :size]))
    assert torch.equal(a_view, a_rand)
    assert torch.equal(view.log_std, policy.log_std)
    assert torch.allclose(v_view, v_zero, atol=1e-5)  # the critic at privileged inputs 0


def _recipe(tmp_path, extra=""):
    path = tmp_path / "priv.yml"
    path.write_text(
        "FurutaNav-v0:\n"
        "  n_timesteps: 256\n"
        "  policy: MlpPolicy\n"
        "  privileged_critic: true\n"
        "  n_envs: 2\n"
        '  normalize: "dict(norm_obs=True, norm_reward=True)"\n'
        "  n_steps: 64\n  batch_size: 64\n  n_epochs: 2\n"
        '  policy_kwargs: "dict(net_arch=[16, 16], log_std_init=-2.0)"\n' + extra,
        encoding="utf-8",
    )
    return path


def _config(kit, tmp_path, **changes):
    """A tiny PPO run of the privileged recipe on FurutaNav-v0, θ1 masked, history 2."""
    fields = {"env_id": "FurutaNav-v0", "hyperparams": _recipe(tmp_path), "overrides": {}}
    fields["env_kwargs"] = OPTIONS
    return kit.tiny_config("ppo", tmp_path / "run", **{**fields, **changes})


def test_the_switch_is_checked(tmp_path):
    assert resolve("ppo", "FurutaNav-v0", _recipe(tmp_path)).privileged_critic
    hp = resolve("ppo", "FurutaNav-v0", _recipe(tmp_path))
    assert hp.algo_kwargs["policy"] is PrivilegedActorCriticPolicy
    assert hp.algo_kwargs["policy_kwargs"]["n_privileged"] == K
    assert not resolve("ppo", "FurutaNav-v0").privileged_critic
    with pytest.raises(HyperparamError, match="true or false"):
        resolve("ppo", "FurutaNav-v0", _recipe(tmp_path), {"privileged_critic": "yes"})
    with pytest.raises(HyperparamError, match="ppo, a2c only"):
        resolve("sac", "FurutaNav-v0", _recipe(tmp_path), {"privileged_critic": True})
    with pytest.raises(HyperparamError, match="sets share_features_extractor"):
        resolve(
            "ppo",
            "FurutaNav-v0",
            _recipe(tmp_path),
            {"policy_kwargs": "dict(share_features_extractor=True)"},
        )


def test_saved_run_plays_the_standard_observation_as_the_live_actor(tmp_path, kit):
    grab = kit.Grab()
    config = _config(kit, tmp_path, residual="lqg-track", callbacks=[grab], eval_freq=128)
    run_dir = train(config)
    model = grab.model
    assert isinstance(model.policy, PrivilegedActorCriticPolicy)
    spec = json.loads((run_dir / "policy.json").read_text())
    size = 6 * OPTIONS["history"]
    assert spec["observation_space"]["shape"] == [size]
    assert len(spec["normalization"]["mean"]) == size
    assert spec["policy_class"].endswith(".ActorCriticPolicy")
    assert "n_privileged" not in spec["policy_kwargs"]
    assert json.loads((run_dir / "evaluations.json").read_text())  # played on the standard obs

    loaded = load_policy(run_dir)
    vecnorm = model.get_vec_normalize_env()
    obs = kit.sample_observations(16, seed=2)
    live, norm = deployable(model, None)
    assert live.observation_space.shape == (size,) and norm is None  # what training evaluates
    # the loaded agent (standard observation) against the live model on [obs, privileged]
    loaded.reset()
    action, _ = loaded.predict(obs, episode_start=np.ones(16, dtype=bool))
    seen = loaded.agent_observation(obs, np.ones(16, dtype=bool))  # the same history
    rng = np.random.default_rng(3)
    for privileged in (np.zeros((16, K)), rng.normal(size=(16, K)) * 3.0):
        full = np.concatenate([seen, privileged], axis=1).astype(np.float32)
        raw, _ = model.predict(vecnorm.normalize_obs(full), deterministic=True)
        base = make_residual("lqg-track", dt=0.01, torque_limit=0.2)
        b, _ = base.predict(obs, episode_start=np.ones(16, dtype=bool))
        np.testing.assert_array_equal(action, np.clip(raw + b, -1.0, 1.0))

    # export-policy (from model.zip and vecnormalize.pkl) writes the same actor
    from agents.rundir import export_policy

    before = (run_dir / "policy.pt").read_bytes()
    export_policy(run_dir)
    again = load_policy(run_dir)
    again.reset()
    np.testing.assert_array_equal(
        again.predict(obs, episode_start=np.ones(16, dtype=bool))[0], action
    )
    assert (run_dir / "policy.pt").read_bytes() == before


def test_privileged_critic_needs_the_native_vec_env(tmp_path, kit):
    from agents.errors import ConfigError

    config = _config(kit, tmp_path, vec_env="dummy")
    with pytest.raises(ConfigError, match="native vec_env"):
        train(config)


def test_an_interrupted_privileged_run_resumes_with_its_critic_and_features(tmp_path, kit):
    import dataclasses

    from agents import TrainingInterrupted, saved_config

    out = tmp_path / "run"
    config = _config(kit, tmp_path, callbacks=[kit.InterruptAt(200)])  # 2nd rollout of 128
    with pytest.raises(TrainingInterrupted):
        train(config)
    grab = kit.Grab()
    train(dataclasses.replace(saved_config(out), resume=out, callbacks=[grab]))
    assert grab.start_timesteps == 128 and grab.model.num_timesteps >= 256
    assert isinstance(grab.model.policy, PrivilegedActorCriticPolicy)
    assert grab.model.observation_space.shape == (6 * OPTIONS["history"] + K,)
    policy = load_policy(out)
    action, _ = policy.predict(kit.sample_observations(4))
    assert action.shape == (4, 1) and np.all(np.isfinite(action))
