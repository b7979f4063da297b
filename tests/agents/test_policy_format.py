"""The safe policy format: every registered policy class round-trips without pickle."""

from __future__ import annotations

import json

import numpy as np
import pytest
import sb3_contrib
import stable_baselines3
import torch
from stable_baselines3.common.vec_env import VecNormalize

from agents import RunError
from agents.policy_format import (
    FORMAT_VERSION,
    ObsNormalization,
    read_policy,
    register_policy_class,
    write_policy,
)
from agents.vec_env import FurutaSB3VecEnv

ALGOS = {
    "ppo": stable_baselines3.PPO,
    "a2c": stable_baselines3.A2C,
    "sac": stable_baselines3.SAC,
    "td3": stable_baselines3.TD3,
    "ddpg": stable_baselines3.DDPG,
    "tqc": sb3_contrib.TQC,
    "crossq": sb3_contrib.CrossQ,
    "recurrentppo": sb3_contrib.RecurrentPPO,
}


@pytest.fixture(scope="module")
def venv():
    """Two Furuta envs under VecNormalize with non-trivial statistics."""
    env = VecNormalize(FurutaSB3VecEnv("FurutaHold-v0", 2, seed=0))
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(20):
        env.step(rng.uniform(-1, 1, (2, 1)).astype(np.float32))
    return env


@pytest.mark.parametrize("algo", list(ALGOS))
def test_round_trip_equals_sb3(algo, venv, kit, tmp_path):
    cls = ALGOS[algo]
    policy_name = "MlpLstmPolicy" if algo == "recurrentppo" else "MlpPolicy"
    small = {"net_arch": [8]} if algo != "crossq" else {"net_arch": {"pi": [8], "qf": [8]}}
    if algo == "recurrentppo":  # sizes the policy class does not report itself
        small.update(lstm_hidden_size=6, enable_critic_lstm=False, shared_lstm=False)
    model = cls(policy_name, venv, device="cpu", seed=1, policy_kwargs=small)
    write_policy(tmp_path, algo, model.policy, venv, model.policy_kwargs)
    spec = json.loads((tmp_path / "policy.json").read_text())
    assert spec["format_version"] == FORMAT_VERSION and spec["algorithm"] == algo
    safe = read_policy(tmp_path)
    obs = kit.sample_observations(32)
    normalized = venv.normalize_obs(obs)
    np.testing.assert_array_equal(safe.normalize_obs(obs), normalized)
    expected, _ = model.predict(normalized, deterministic=True)
    np.testing.assert_array_equal(safe.predict(normalized)[0], expected)
    if safe.recurrent:
        with pytest.raises(NotImplementedError):
            safe.torch_module()
        return
    module = safe.torch_module()
    x = torch.tensor(obs, requires_grad=True)
    action = module(x)
    np.testing.assert_allclose(action.detach().numpy(), expected, atol=1e-6)
    action.sum().backward()
    assert torch.all(torch.isfinite(x.grad)) and float(x.grad.abs().sum()) > 0


def test_statistics_round_trip_bit_for_bit(venv, tmp_path):
    norm = ObsNormalization.from_vecnormalize(venv)
    model = stable_baselines3.PPO("MlpPolicy", venv, device="cpu", policy_kwargs={"net_arch": [4]})
    write_policy(tmp_path, "ppo", model.policy, norm)
    back = read_policy(tmp_path).normalization
    assert back is not None
    np.testing.assert_array_equal(back.mean, venv.obs_rms.mean)
    np.testing.assert_array_equal(back.var, venv.obs_rms.var)
    assert (back.clip_obs, back.epsilon, back.count) == (
        venv.clip_obs,
        venv.epsilon,
        venv.obs_rms.count,
    )


def test_an_unregistered_class_is_refused_until_registered(venv, tmp_path):
    from stable_baselines3.common.policies import ActorCriticPolicy

    class MyPolicy(ActorCriticPolicy):
        pass

    model = stable_baselines3.PPO(MyPolicy, venv, device="cpu", policy_kwargs={"net_arch": [4]})
    with pytest.raises(ValueError, match="is not registered"):
        write_policy(tmp_path, "ppo", model.policy)
    register_policy_class(MyPolicy)
    write_policy(tmp_path, "ppo", model.policy)
    assert type(read_policy(tmp_path).policy) is MyPolicy


def test_a_class_outside_the_allowed_namespaces_is_not_written(venv, tmp_path):
    import collections

    model = stable_baselines3.PPO("MlpPolicy", venv, device="cpu", policy_kwargs={"net_arch": [4]})
    model.policy.features_extractor_class = collections.OrderedDict
    with pytest.raises(ValueError, match="only classes of"):
        write_policy(tmp_path, "ppo", model.policy)
    with pytest.raises(RunError, match=r"has no policy\.json"):
        read_policy(tmp_path)
