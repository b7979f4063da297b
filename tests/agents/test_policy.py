"""load_policy: clear errors for anything that is not a complete run, and the policy interface."""

from __future__ import annotations

import json
import pickle
import shutil
import zipfile

import numpy as np
import pytest
import stable_baselines3

from agents import RunError, load_policy, train
from experiments.cli import main


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, kit):
    return train(kit.tiny_config("ppo", tmp_path_factory.mktemp("policy") / "run"))


@pytest.fixture
def copy(run_dir, tmp_path):
    """A fresh copy of the trained run, to damage."""
    return shutil.copytree(run_dir, tmp_path / "copy")


def _foreign_zip(path):
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("hello.txt", "not a model")


def _other_env_model(path):
    stable_baselines3.PPO("MlpPolicy", "Pendulum-v1", device="cpu").save(path)


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda d: shutil.rmtree(d), "does not exist"),
        (lambda d: (d / "metadata.json").unlink(), "has no metadata.json: not a furuta train run"),
        (lambda d: (d / "metadata.json").write_text("{not json"), "not valid JSON"),
        (lambda d: (d / "metadata.json").write_text("[1, 2]"), "expected a JSON object"),
        (lambda d: (d / "metadata.json").write_text('{"schema": 1}'), "missing algorithm"),
        (lambda d: (d / "model.zip").unlink(), "has no model.zip"),
        (
            lambda d: (d / "model.zip").write_bytes(b"garbage" * 100),
            "not a valid Stable-Baselines3",
        ),
        (
            lambda d: (d / "model.zip").write_bytes((d / "model.zip").read_bytes()[:3000]),
            "not a valid Stable-Baselines3 PPO model",
        ),
        (lambda d: _foreign_zip(d / "model.zip"), "not a valid Stable-Baselines3 PPO model"),
        (lambda d: _other_env_model(d / "model.zip"), "is not a Furuta agent"),
        (lambda d: (d / "vecnormalize.pkl").unlink(), "has no vecnormalize.pkl"),
        (lambda d: (d / "vecnormalize.pkl").write_bytes(b"\x80\x05junk"), "cannot load"),
        (
            lambda d: (d / "vecnormalize.pkl").write_bytes(pickle.dumps({"a": 1})),
            "does not hold VecNormalize statistics",
        ),
    ],
)
def test_damaged_runs_give_one_line_errors(copy, damage, message, capsys):
    damage(copy)
    with pytest.raises(RunError) as exc:
        load_policy(copy)
    assert message in str(exc.value) and "\n" not in str(exc.value)
    # The CLI turns it into a usage error (exit 2), not a traceback.
    with pytest.raises(SystemExit) as code:
        main(["rollout", "--env", "FurutaHold-v0", "--policy", str(copy), "--steps", "5"])
    assert code.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    # (experiments' make_policy words the missing directory itself)
    assert message in err if copy.exists() else "nor an existing run" in err


def test_metadata_with_a_foreign_schema_or_algorithm(copy):
    meta = json.loads((copy / "metadata.json").read_text())
    (copy / "metadata.json").write_text(json.dumps({**meta, "schema": "other/9"}))
    with pytest.raises(RunError, match="schema 'other/9'"):
        load_policy(copy)
    (copy / "metadata.json").write_text(json.dumps({**meta, "algorithm": "dqn"}))
    with pytest.raises(RunError, match="unknown algorithm 'dqn'"):
        load_policy(copy)


def test_loads_from_the_directory_or_its_model_zip(run_dir, kit):
    obs = kit.sample_observations(8)
    a = load_policy(run_dir)
    b = load_policy(run_dir / "model.zip")
    np.testing.assert_array_equal(a.predict(obs)[0], b.predict(obs)[0])
    assert a.metadata["algorithm"] == "ppo" and "ppo" in repr(a)


def test_predict_checks_its_input(run_dir):
    policy = load_policy(run_dir)
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros(4))
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros((2, 6)))
    with pytest.raises(ValueError, match="finite"):
        policy.predict(np.full(5, np.nan))
    state = object()
    assert policy.predict(np.zeros(5), state=state)[1] is state


@pytest.mark.parametrize("mode", ["single", "vector_entry_point", "sync"])
def test_loads_for_a_single_or_vector_env(run_dir, mode):
    import gymnasium as gym

    if mode == "single":
        env = gym.make("FurutaHold-v0")
    else:
        env = gym.make_vec("FurutaHold-v0", 3, vectorization_mode=mode)
    policy = load_policy(run_dir, env)
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs)
    assert action.shape == np.shape(env.action_space.sample())
    np.testing.assert_array_equal(action, load_policy(run_dir).predict(obs)[0])
    env.step(action)
    env.close()


def test_load_policy_refuses_other_envs_and_warns_about_other_settings(run_dir):
    import gymnasium as gym

    with pytest.raises(TypeError, match="not a Furuta environment"):
        load_policy(run_dir, gym.make_vec("CartPole-v1", 2, vectorization_mode="sync"))
    slower = gym.make_vec("FurutaHold-v0", 2, vectorization_mode="sync", control_hz=50.0)
    with pytest.warns(UserWarning, match=r"dt 0\.01 in training, 0\.02 here"):
        load_policy(run_dir, slower)
