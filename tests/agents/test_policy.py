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


def _edit_spec(directory, change):
    """Change policy.json and re-hash it into metadata.json (a consistent but bad file)."""
    from agents.policy_format import sha256

    spec = json.loads((directory / "policy.json").read_text())
    change(spec)
    (directory / "policy.json").write_text(json.dumps(spec))
    meta = json.loads((directory / "metadata.json").read_text())
    meta["sha256"]["policy.json"] = sha256(directory / "policy.json")
    (directory / "metadata.json").write_text(json.dumps(meta))


def _set(key, value):
    def change(spec):
        spec[key] = value

    return change


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda d: shutil.rmtree(d), "does not exist"),
        (lambda d: (d / "metadata.json").unlink(), "run interrupted, last checkpoint at 256 steps"),
        (
            lambda d: [(d / "metadata.json").unlink(), shutil.rmtree(d / "checkpoints")],
            "has no metadata.json: not a furuta train run",
        ),
        (lambda d: (d / "metadata.json").write_text("{not json"), "not valid JSON"),
        (lambda d: (d / "metadata.json").write_text("[1, 2]"), "expected a JSON object"),
        (lambda d: (d / "metadata.json").write_text('{"schema": 1}'), "missing algorithm"),
        (lambda d: (d / "policy.json").unlink(), "furuta export-policy"),
        (lambda d: (d / "policy.pt").unlink(), "has no policy.pt"),
        (lambda d: (d / "policy.pt").write_bytes(b"garbage" * 100), "SHA-256 differs"),
        (lambda d: (d / "policy.json").write_text("{}"), "SHA-256 differs"),
        (lambda d: _edit_spec(d, _set("format_version", 99)), "format version 99"),
        (lambda d: _edit_spec(d, _set("format", "x")), "is not a furuta-gym/policy file"),
        (lambda d: _edit_spec(d, _set("policy_class", "os.system")), "is not registered"),
        (lambda d: _edit_spec(d, _set("weights_sha256", "0")), "different saves"),
        (lambda d: _edit_spec(d, _set("observation_space", {"type": "Dict"})), "not a valid Box"),
        (
            lambda d: _edit_spec(
                d, lambda s: s["policy_kwargs"].update(activation_fn={"__class__": "os.system"})
            ),
            "class 'os.system' is not allowed",
        ),
        (
            lambda d: _edit_spec(d, lambda s: s["policy_kwargs"].update(net_arch=[7])),
            "does not fit the architecture",
        ),
        (
            lambda d: _edit_spec(d, lambda s: s["normalization"].update(mean=[0.0, 1.0])),
            "do not fit observations",
        ),
        (
            lambda d: _edit_spec(d, lambda s: s["normalization"].update(var=[-1.0] * 5)),
            "not finite and non-negative",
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


class _Payload:
    """A pickle that creates a marker file when it is loaded."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _plant_pickles(directory, marker):
    """Replace model.zip's data and vecnormalize.pkl by pickles that create ``marker``."""
    import base64

    import cloudpickle

    payload = base64.b64encode(cloudpickle.dumps(_Payload(marker))).decode()
    with zipfile.ZipFile(directory / "model.zip") as z:
        parts = {name: z.read(name) for name in z.namelist()}
    data = json.loads(parts["data"])
    data["policy_class"] = {":type:": "<class 'type'>", ":serialized:": payload}
    parts["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(directory / "model.zip", "w") as z:
        for name, blob in parts.items():
            z.writestr(name, blob)
    (directory / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(marker)))


def test_a_folder_with_malicious_pickles_is_evaluated_without_running_them(copy, tmp_path):
    marker = tmp_path / "pwned"
    _plant_pickles(copy, marker)
    # The planted pickles are live: SB3's loader would run them.
    with pytest.raises(Exception):  # noqa: B017  (whatever the payload's object breaks)
        stable_baselines3.PPO.load(copy / "model.zip", device="cpu")
    assert marker.exists()
    marker.unlink()
    pickle.loads((copy / "vecnormalize.pkl").read_bytes()).close()
    assert marker.exists()
    marker.unlink()
    # Every evaluation path reads the safe files only.
    assert main(["rollout", "--env", "FurutaHold-v0", "--policy", str(copy), "--steps", "5"]) == 0
    out = tmp_path / "eval"
    argv = ["evaluate", "--policy", str(copy), "--episodes", "1", "--out", str(out)]
    assert main([*argv, "--scenario", "hold", "--no-progress"]) == 0
    assert not marker.exists()


def test_weights_holding_a_pickled_object_are_refused(copy, tmp_path):
    import torch

    from agents.policy_format import sha256

    marker = tmp_path / "pwned"
    torch.save({"w": _Payload(marker)}, copy / "policy.pt")
    spec = json.loads((copy / "policy.json").read_text())
    spec["weights_sha256"] = sha256(copy / "policy.pt")
    (copy / "policy.json").write_text(json.dumps(spec))
    meta = json.loads((copy / "metadata.json").read_text())
    meta["sha256"]["policy.json"] = sha256(copy / "policy.json")
    meta["sha256"]["policy.pt"] = spec["weights_sha256"]
    (copy / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(RunError, match=r"cannot load .*policy\.pt"):
        load_policy(copy)
    assert not marker.exists()


def test_safe_files_act_exactly_like_the_sb3_model(run_dir, kit):
    """The policy rebuilt from JSON + tensors equals SB3's own load, bit for bit."""
    from stable_baselines3.common.vec_env import VecNormalize

    obs = kit.sample_observations(64)
    sb3 = stable_baselines3.PPO.load(run_dir / "model.zip", device="cpu")
    with open(run_dir / "vecnormalize.pkl", "rb") as f:
        normalizer = pickle.load(f)
    assert isinstance(normalizer, VecNormalize)
    expected, _ = sb3.predict(normalizer.normalize_obs(obs), deterministic=True)
    policy = load_policy(run_dir)
    np.testing.assert_array_equal(policy.normalize(obs), normalizer.normalize_obs(obs))
    np.testing.assert_array_equal(policy.predict(obs)[0], expected)


def test_torch_module_is_predict_and_differentiable(run_dir, kit):
    import torch

    policy = load_policy(run_dir)
    module = policy.torch_module()
    obs = torch.tensor(kit.sample_observations(16), requires_grad=True)
    action = module(obs)
    np.testing.assert_allclose(
        action.detach().numpy(), policy.predict(obs.detach().numpy())[0], atol=1e-6
    )
    action.sum().backward()
    assert obs.grad is not None and torch.all(torch.isfinite(obs.grad))
    assert float(obs.grad.abs().sum()) > 0


def test_an_old_run_names_export_policy_which_converts_it(copy, kit, capsys):
    obs = kit.sample_observations(8)
    expected = load_policy(copy).predict(obs)[0]
    for snapshot in (copy, copy / "best", *sorted((copy / "checkpoints").iterdir())):
        if (snapshot / "policy.json").exists():
            (snapshot / "policy.json").unlink()
            (snapshot / "policy.pt").unlink()
            meta = json.loads((snapshot / "metadata.json").read_text())
            del meta["sha256"]
            (snapshot / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(RunError, match=f"convert it with: furuta export-policy {copy}$"):
        load_policy(copy)
    with pytest.raises(SystemExit) as code:  # stdin is no terminal here: --yes is needed
        main(["export-policy", str(copy)])
    assert code.value.code == 2
    err = capsys.readouterr().err
    assert "will unpickle" in err and "pass --yes" in err
    assert not (copy / "policy.json").exists()
    assert main(["export-policy", "--yes", str(copy)]) == 0
    assert "policy.json" in capsys.readouterr().out
    np.testing.assert_array_equal(load_policy(copy).predict(obs)[0], expected)
    with pytest.raises(SystemExit) as code:
        main(["export-policy", str(copy / "nothing")])
    assert code.value.code == 2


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


@pytest.mark.parametrize(
    ("command", "extra"),
    [
        ("rollout", ["--steps", "3"]),
        ("play", ["--headless", "--duration", "0.05"]),
    ],
)
@pytest.mark.parametrize(
    ("option", "message"),
    [("control_hz=50", "dt 0.01 in training, 0.02 here"), ("privileged=True", "privileged=False")],
)
def test_rollout_and_play_warn_about_other_settings(run_dir, command, extra, option, message):
    argv = [command, "--env", "FurutaHold-v0", "--policy", str(run_dir), *extra]
    with pytest.warns(UserWarning, match=message):
        assert main([*argv, "--env-kwargs", option]) == 0


def test_a_recurrent_policy_keeps_its_lstm_state_between_calls(tmp_path, kit):
    """ppo_lstm: predict(state=None) continues from the policy's own LSTM state, as the
    baselines keep their memory; reset() and episode_start clear it; evaluation runs it."""
    from agents.evaluation import evaluate

    policy = load_policy(train(kit.tiny_config("ppo_lstm", tmp_path / "lstm")))
    assert policy.recurrent
    model = policy.model
    obs = kit.sample_observations(8)
    norm = policy.normalize(obs)
    starts = np.ones(8, dtype=np.float32)
    first, s1 = model.predict(norm, episode_start=starts, deterministic=True)
    second, _ = model.predict(norm, state=s1, episode_start=0 * starts, deterministic=True)
    assert not np.array_equal(first, second)  # the memory matters
    a1, state = policy.predict(obs)
    a2, _ = policy.predict(obs)  # state=None: its own memory
    np.testing.assert_array_equal(a1, first.reshape(8, 1))
    np.testing.assert_array_equal(a2, second.reshape(8, 1))
    again, _ = policy.predict(obs, state=state)  # an explicit state is used as given
    np.testing.assert_array_equal(again, a2)
    policy.reset()
    np.testing.assert_array_equal(policy.predict(obs)[0], a1)
    policy.predict(obs)
    np.testing.assert_array_equal(policy.predict(obs, episode_start=np.ones(8))[0], a1)
    episodes = evaluate(policy, "FurutaHold-v0", n_episodes=2, seed=7)
    assert len(episodes) == 2 and all(e["length"] >= 1 for e in episodes)
