"""ONNX export (agents.onnx_export, furuta export-policy --onnx): onnxruntime reproduces
``predict`` along whole episodes, memory included, for the shipped agents and the baselines."""

from __future__ import annotations

import json
import re
import shutil
import sys
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym
from agents.onnx_export import ExportError, policy_graph, read_metadata
from agents.pretrained import shipped
from experiments.cli import main
from experiments.run.policies import make_policy
from furuta_gym.observation import OBSERVATION_OPTIONS
from furuta_gym.runinfo import sha256

ort = pytest.importorskip("onnxruntime")

AGENTS = [
    (name, seed)
    for name in ("ppo-residual-lqr", "ppo-residual-swingup")
    for seed in range(len(shipped().get(name, ())))
]
BASELINES = [("lqr", "FurutaNav-v0"), ("lqg", "FurutaNav-v0"), ("hinf", "FurutaNav-v0")]
BASELINES += [("lqg-track", "FurutaNav-v0")]  # its command feedforward is in the graph
BASELINES += [("hinf-pole", "FurutaNav-v0"), ("swingup", "FurutaSwingUp-v0")]


def _export(source: str, out: Path, *extra: str) -> Path:
    assert main(["export-policy", source, "--onnx", str(out), *extra]) == 0
    return out


class Runner:
    """An exported policy in onnxruntime, one row, its state fed back (zeros: just reset)."""

    def __init__(self, path: Path) -> None:
        self.session = ort.InferenceSession(str(path))
        self.inputs = {i.name: i for i in self.session.get_inputs()}
        self.state = None
        self.reset()

    def reset(self) -> None:
        if "state" in self.inputs:
            self.state = np.zeros((1, self.inputs["state"].shape[1]))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        feed = {"observation": obs.reshape(1, -1).astype(np.float32)}
        if self.state is None:
            return self.session.run(None, feed)[0][0]
        feed["state"] = self.state
        action, self.state = self.session.run(None, feed)
        return action[0]


def _compare(policy, runner: Runner, env, episodes: int, steps: int, seed: int) -> list:
    """Worst |onnx - predict| over ``episodes`` episodes driven by ``predict``; the states."""
    worst, states = 0.0, []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        policy.reset()
        runner.reset()
        for _ in range(steps):
            expected, _ = policy.predict(obs)
            got = runner(obs)
            assert got.dtype == np.float32 and got.shape == (1,)
            worst = max(worst, float(np.abs(got - expected).max()))
            if runner.state is not None:
                states.append(runner.state[0].copy())
            obs, _, terminated, truncated, _ = env.step(expected)
            if terminated or truncated:
                break
    assert worst <= 1e-5, worst
    return states


@pytest.mark.parametrize(("name", "seed"), AGENTS)
def test_shipped_agents_match_predict_along_episodes(name, seed, tmp_path):
    path = shipped()[name][seed]
    meta = json.loads((path / "metadata.json").read_text())
    out = _export(str(path), tmp_path / "agent.onnx")
    raw = {k: v for k, v in meta["env_kwargs"].items() if k not in OBSERVATION_OPTIONS}
    env = gym.make(meta["env_id"], **raw)  # randomized plants, noise and delays, as in training
    policy = make_policy(str(path), env)
    runner = Runner(out)
    swingup = meta["env_id"] == "FurutaSwingUp-v0"
    states = _compare(policy, runner, env, episodes=2, steps=400 if swingup else 100, seed=11)
    info = read_metadata(out)
    assert info["state_layout"][0].startswith("started")
    assert len(info["state_layout"]) == runner.inputs["state"].shape[1]
    assert info["source_sha256"] == sha256(path / "policy.json")
    assert info["source_files_sha256"]["policy.pt"] == sha256(path / "policy.pt")
    assert info["env_id"] == meta["env_id"]
    assert info["env_options"] == raw
    assert (info["control_period_s"], info["torque_limit_nm"]) == (0.01, 0.2)
    assert info["package_version"] == furuta_gym.__version__
    assert len(info["observation_layout"]) == env.observation_space.shape[0]
    if swingup:  # the base's switch ran both ways inside the graph: pumping, then catching
        catching = np.array([s[-1] for s in states])
        assert set(np.unique(catching)) == {0.0, 1.0}
    env.close()


@pytest.mark.parametrize(("name", "env_id"), BASELINES)
def test_baselines_match_predict_along_episodes(name, env_id, tmp_path):
    out = _export(name, tmp_path / f"{name}.onnx", "--env", env_id)
    env = gym.make(env_id, angle_noise_std=1e-3, measurement_delay=1)
    runner = Runner(out)
    memoryless = name in ("lqr", "hinf-pole")
    assert ("state" not in runner.inputs) == memoryless
    assert len(runner.session.get_outputs()) == (1 if memoryless else 2)
    _compare(make_policy(name, env), runner, env, episodes=2, steps=200, seed=3)
    info = read_metadata(out)
    assert info["env_id"] == env_id and info["source"] == f"baseline {name}"
    assert re.fullmatch(r"[0-9a-f]{64}", info["source_sha256"])
    env.close()


def test_swingup_switch_and_lqg_catch_inside_the_graph(tmp_path):
    """A whole swing-up at 10 ms of delay: the graph pumps on its held energy, switches to
    the lqg-catch with the catch's state initialized at the switch, and holds, as predict."""
    out = _export("swingup", tmp_path / "swingup.onnx", "--env", "FurutaSwingUp-v0")
    env = gym.make("FurutaSwingUp-v0", angle_noise_std=1e-3, measurement_delay=1)
    runner = Runner(out)
    layout = read_metadata(out)["state_layout"]
    assert any("held reduced energy" in label for label in layout)
    assert any("catch lqg-catch xi" in label for label in layout)
    states = _compare(make_policy("swingup", env), runner, env, episodes=1, steps=600, seed=4)
    catching = np.array([s[layout.index("swingup catching (0 or 1)")] for s in states])
    assert catching[0] == 0.0 and catching[-1] == 1.0
    env.close()


def test_swingup_graph_with_a_memoryless_catch_matches_predict():
    """The same graph logic with the memoryless ``hinf-pole`` catch (no catch state): the
    torch graph gives predict's actions along a swing-up, through the switch."""
    import torch

    from baselines.swingup import SwingUpController

    env = gym.make("FurutaSwingUp-v0", measurement_delay=1)
    ctl = SwingUpController.for_env(env, catch="hinf-pole")
    graph = policy_graph(ctl)
    assert graph.state_size == 3  # started, catching, held energy
    obs, _ = env.reset(seed=6)
    state = torch.zeros((1, graph.state_size), dtype=torch.float64)
    caught = []
    for _ in range(500):
        expected, _ = ctl.predict(obs)
        with torch.no_grad():
            action, state = graph(torch.tensor(obs[None, :]), state)
        np.testing.assert_allclose(action.numpy()[0], expected, atol=1e-5, rtol=0)
        caught.append(bool(ctl.catching[0]))
        obs, *_ = env.step(expected)
    assert caught[0] is False and caught[-1] is True
    env.close()


def test_a_batch_with_rows_reset_apart_matches_episode_start(tmp_path):
    """Rows of one batch: zeroing one row's state is that row's episode_start."""
    out = _export("ppo-residual-lqr", tmp_path / "agent.onnx")
    envs = gym.make_vec("FurutaNav-v0", 3, vectorization_mode="sync")
    policy = make_policy("ppo-residual-lqr", envs)
    session = ort.InferenceSession(str(out))
    obs, _ = envs.reset(seed=5)
    state = np.zeros((3, session.get_inputs()[1].shape[1]))
    for step in range(60):
        starts = np.array([step == 30, False, step == 45])
        state[starts] = 0.0
        expected, _ = policy.predict(obs, episode_start=starts if step else None)
        action, state = session.run(None, {"observation": obs.astype(np.float32), "state": state})
        np.testing.assert_allclose(action, expected, atol=1e-5, rtol=0)
        obs, *_ = envs.step(expected)
    envs.close()


def test_the_same_source_exports_the_same_bytes(tmp_path):
    a = _export("lqg", tmp_path / "a.onnx")
    b = _export("lqg", tmp_path / "b.onnx")
    assert a.read_bytes() == b.read_bytes()


def test_an_existing_file_needs_overwrite(tmp_path, capsys):
    out = tmp_path / "p.onnx"
    out.write_bytes(b"keep")
    with pytest.raises(SystemExit) as code:
        main(["export-policy", "lqr", "--onnx", str(out)])
    assert code.value.code == 2 and out.read_bytes() == b"keep"
    assert "--overwrite" in capsys.readouterr().err
    _export("lqr", out, "--overwrite")
    assert read_metadata(out)["source"] == "baseline lqr"


@pytest.mark.parametrize("where", ["under_a_file", "missing_dir", "a_dir"])
def test_an_unwritable_output_exits_2(where, tmp_path, capsys):
    (tmp_path / "file").write_text("")
    out = {
        "under_a_file": tmp_path / "file" / "p.onnx",
        "missing_dir": tmp_path / "no" / "p.onnx",
        "a_dir": tmp_path,
    }[where]
    with pytest.raises(SystemExit) as code:
        main(["export-policy", "lqr", "--onnx", str(out)])
    assert code.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_run_saved_before_the_safe_format_names_the_conversion(tmp_path, capsys):
    old = tmp_path / "old"
    shutil.copytree(shipped()["ppo-residual-lqr"][0], old)
    (old / "policy.json").unlink()
    meta = json.loads((old / "metadata.json").read_text())
    del meta["sha256"]
    (old / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(SystemExit) as code:
        main(["export-policy", str(old), "--onnx", str(tmp_path / "p.onnx")])
    assert code.value.code == 2
    assert f"furuta export-policy {old}" in capsys.readouterr().err
    assert not (tmp_path / "p.onnx").exists()


def test_a_recurrent_agent_carries_its_lstm_state(tmp_path, kit):
    """ppo_lstm: the actor's LSTM hidden and cell states travel in ``state``."""
    import torch

    from agents import train

    torch.set_num_threads(1)
    overrides = {**kit.tiny_config("ppo_lstm", tmp_path).overrides}
    overrides["policy_kwargs"] = "dict(lstm_hidden_size=8, net_arch=[16])"
    config = kit.tiny_config("ppo_lstm", tmp_path / "run", timesteps=64, overrides=overrides)
    run = train(config)
    out = _export(str(run), tmp_path / "lstm.onnx")
    env = gym.make("FurutaHold-v0", angle_noise_std=1e-3, measurement_delay=1)
    runner = Runner(out)
    assert runner.inputs["state"].shape[1] == 1 + 2 * 8
    states = _compare(make_policy(str(run), env), runner, env, episodes=2, steps=80, seed=21)
    assert np.abs(np.array(states)[:, 1:]).max() > 0  # the LSTM state is used, not zeros
    env.close()


def test_a_recurrent_policy_without_an_actor_lstm_exits_1(tmp_path, capsys, monkeypatch):
    from agents.policy import LoadedPolicy

    run = tmp_path / "run"
    shutil.copytree(shipped()["ppo-residual-lqr"][0], run)
    lstm = LoadedPolicy(SimpleNamespace(recurrent=True), metadata={"algorithm": "ppo_lstm"})
    monkeypatch.setattr("experiments.run.policies.make_policy", lambda name, env: lstm)
    assert main(["export-policy", str(run), "--onnx", str(tmp_path / "p.onnx")]) == 1
    assert "recurrent" in capsys.readouterr().err
    assert not (tmp_path / "p.onnx").exists()


def test_without_onnx_it_names_the_deploy_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "onnx", None)  # import onnx fails
    assert main(["export-policy", "lqr", "--onnx", str(tmp_path / "p.onnx")]) == 1
    assert "deploy" in capsys.readouterr().err
    assert not (tmp_path / "p.onnx").exists()


def test_an_unknown_controller_is_not_exported():
    from baselines.controllers import Controller

    class Mystery(Controller):
        name = "mystery"

    with pytest.raises(ExportError, match="mystery"):
        policy_graph(Mystery())


def test_the_deploy_page_loop_runs(tmp_path, monkeypatch):
    page = Path(__file__).resolve().parents[2] / "docs" / "site" / "deploy.md"
    (block,) = re.findall(r"```py\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)
    monkeypatch.chdir(tmp_path)
    _export("hinf", tmp_path / "hinf.onnx")
    scope: dict = {"__name__": "deploy"}
    exec(compile(block, "docs/site/deploy.md", "exec"), scope)
    hinf = make_policy("hinf", gym.make("FurutaNav-v0"))
    expected = [hinf.predict(o)[0][0] * 0.2 for o in scope["observations"]]
    np.testing.assert_allclose(scope["torques"], expected, atol=1e-6, rtol=0)
