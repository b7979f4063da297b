"""The hyperparameter files: rl-baselines3-zoo reads them unchanged, and we read them alike."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
import torch
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import ConstantSchedule

import furuta_gym
from agents.errors import HyperparamError
from agents.hyperparams import ALGOS, SCHEDULE_KEYS, default_file, resolve, safe_eval
from agents.vec_env import FurutaSB3VecEnv

CASES = [(algo, env_id) for algo in sorted(ALGOS) for env_id in furuta_gym.ENV_IDS]


def _zoo(algo: str, env_id: str, tmp_path):
    """rl_zoo3's own reading and preprocessing of our file (no training)."""
    from rl_zoo3.exp_manager import ExperimentManager

    manager = ExperimentManager(
        argparse.Namespace(),
        algo,
        env_id,
        str(tmp_path),
        config=str(default_file(algo)),
        verbose=0,
    )
    raw, saved = manager.read_hyperparameters()
    hyperparams, env_wrapper, callbacks, vec_env_wrapper = manager._preprocess_hyperparams(raw)
    assert env_wrapper is None and vec_env_wrapper is None and callbacks == []
    env = FurutaSB3VecEnv(env_id, 1)
    hyperparams = manager._preprocess_action_noise(hyperparams, saved, env)
    return manager, hyperparams


@pytest.mark.parametrize(("algo", "env_id"), CASES)
def test_rl_zoo3_reads_our_files_as_we_do(algo, env_id, tmp_path, capsys):
    manager, zoo = _zoo(algo, env_id, tmp_path)
    ours = resolve(algo, env_id)
    assert manager.n_timesteps == ours.n_timesteps
    assert manager.n_envs == ours.n_envs
    assert manager.normalize == (ours.normalize is not None)
    if ours.normalize is not None:
        assert manager.normalize_kwargs == ours.normalize
    assert manager.env_kwargs == ours.env_kwargs
    assert set(zoo) == set(ours.algo_kwargs)
    for key, value in zoo.items():
        mine = ours.algo_kwargs[key]
        if key in SCHEDULE_KEYS:
            # Same value at every point of training (zoo: SimpleLinearSchedule or Constant).
            for progress in (1.0, 0.5, 0.1):
                assert float(mine(progress)) == pytest.approx(float(value(progress)))
        elif key == "action_noise":
            assert type(mine) is type(value)
            np.testing.assert_allclose(mine._sigma, value._sigma)
        else:
            assert mine == value, key


@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_rl_zoo3_builds_the_model_from_our_file(algo, tmp_path, capsys):
    """The zoo's whole set-up (envs through gym.make, VecNormalize, the model) runs."""
    from rl_zoo3.exp_manager import ExperimentManager

    manager = ExperimentManager(
        argparse.Namespace(),
        algo,
        "FurutaHold-v0",
        str(tmp_path),
        config=str(default_file(algo)),
        n_timesteps=64,
        device="cpu",
        verbose=0,
    )
    model, _ = manager.setup_experiment()
    assert type(model).__name__ == ALGOS[algo]
    assert model.observation_space.shape == (5,)
    assert (model.get_vec_normalize_env() is not None) == (
        resolve(algo, "FurutaHold-v0").normalize is not None
    )
    model.env.close()


def test_conversions(tmp_path):
    path = tmp_path / "hp.yml"
    path.write_text(
        "default:\n"
        "  n_timesteps: !!float 2e4\n"
        "  policy: MlpPolicy\n"
        "  learning_rate: lin_1e-3\n"
        "  buffer_size: 5000\n"
        "  train_freq: [4, step]\n"
        "  noise_type: normal\n"
        "  noise_std: 0.2\n"
        "  normalize: true\n"
        "  gamma: 0.95\n"
        "  env_kwargs: {angle_noise_std: 0.001}\n"
        '  policy_kwargs: "dict(net_arch=[32, 32], activation_fn=nn.ReLU)"\n'
    )
    hp = resolve("td3", "FurutaNav-v0", path, overrides={"buffer_size": 7000})
    assert hp.n_timesteps == 20000 and hp.n_envs == 1
    assert hp.normalize == {"gamma": 0.95}  # the algorithm's discount, as the zoo does
    assert hp.env_kwargs == {"angle_noise_std": 0.001}
    kw = hp.algo_kwargs
    assert kw["learning_rate"](1.0) == pytest.approx(1e-3)
    assert kw["learning_rate"](0.25) == pytest.approx(2.5e-4)
    assert kw["train_freq"] == (4, "step") and kw["buffer_size"] == 7000
    assert isinstance(kw["action_noise"], NormalActionNoise)
    assert kw["policy_kwargs"] == {"net_arch": [32, 32], "activation_fn": torch.nn.ReLU}
    assert hp.raw["buffer_size"] == 7000 and hp.raw["learning_rate"] == "lin_1e-3"
    assert hp.source == f"{path}#default"


def test_constant_schedules_and_negative_clip_range(tmp_path):
    path = tmp_path / "hp.yml"
    path.write_text(
        "FurutaHold-v0:\n  n_timesteps: 100\n  policy: MlpPolicy\n"
        "  learning_rate: 0.001\n  clip_range_vf: -1\n"
    )
    kw = resolve("ppo", "FurutaHold-v0", path).algo_kwargs
    assert isinstance(kw["learning_rate"], ConstantSchedule) and kw["learning_rate"](0.3) == 1e-3
    assert kw["clip_range_vf"] == -1.0


def test_safe_eval_allows_the_zoo_idioms_and_nothing_else():
    value = safe_eval(
        "dict(net_arch=dict(pi=[64], vf=[64]), activation_fn=th.nn.Tanh, log_std_init=-2,"
        " optimizer_class=th.optim.Adam, ortho_init=False, squash=None)"
    )
    assert value == {
        "net_arch": {"pi": [64], "vf": [64]},
        "activation_fn": torch.nn.Tanh,
        "log_std_init": -2,
        "optimizer_class": torch.optim.Adam,
        "ortho_init": False,
        "squash": None,
    }
    assert safe_eval("{'norm_obs': True, 'clip_obs': 10.0}") == {"norm_obs": True, "clip_obs": 10.0}
    for text, message in [
        ("__import__('os').system('true')", "only dict"),
        ("dict(a=open('x'))", "only dict"),
        ("dict(a=nn.Module.__subclasses__)", "unknown attribute '__subclasses__'"),
        ("dict(a=th.load)", "only torch module and optimizer classes"),
        ("dict(a=np.zeros)", "unknown name 'np'"),
        ("dict(**x)", "not allowed"),
        ("dict(a=1 + 2)", "unsupported expression"),
        ("dict(a=-'x')", "non-number"),
        ("dict(a=", "cannot parse"),
    ]:
        with pytest.raises(HyperparamError, match=message.replace("(", r"\(")):
            safe_eval(text)


def test_rl_zoo3_trains_on_our_env_and_enjoy_plays_it_back(tmp_path, monkeypatch, capsys):
    """``python -m rl_zoo3.train`` then ``python -m rl_zoo3.enjoy`` on FurutaHold-v0.

    Run in-process (the zoo's entry points read sys.argv), on a tiny budget, with
    episodes cut at 20 steps so enjoy finishes some.
    """
    import sys

    from rl_zoo3.enjoy import enjoy
    from rl_zoo3.train import train as zoo_train

    common = ["--algo", "ppo", "--env", "FurutaHold-v0", "--gym-packages", "furuta_gym"]
    common += ["-f", str(tmp_path / "logs"), "--env-kwargs", "max_episode_steps:20"]
    monkeypatch.chdir(tmp_path)
    train_args = ["-n", "64", "--conf-file", str(default_file("ppo")), "--seed", "1"]
    train_args += ["--eval-freq", "-1", "--device", "cpu", "--hyperparams", "n_steps:32"]
    train_args += ["batch_size:32", "n_epochs:1", "n_envs:2"]
    monkeypatch.setattr(sys, "argv", ["train", *common, *train_args])
    zoo_train()
    assert (tmp_path / "logs/ppo/FurutaHold-v0_1/FurutaHold-v0.zip").is_file()
    capsys.readouterr()
    enjoy_args = ["--exp-id", "1", "-n", "45", "--no-render", "--deterministic", "--device", "cpu"]
    monkeypatch.setattr(sys, "argv", ["enjoy", *common, *enjoy_args])
    enjoy()
    out = capsys.readouterr().out
    assert "Loading running average" in out  # our VecNormalize statistics, read back
    lengths = [line for line in out.splitlines() if line.startswith("Episode Length")]
    assert lengths and all(int(line.split()[-1]) <= 20 for line in lengths)
