"""Training, saving, loading, metadata and resuming, on budgets of a few hundred steps."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import stable_baselines3
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

import furuta_gym
from agents import (
    ALGOS,
    ConfigError,
    RunError,
    TrainingDiverged,
    TrainingInterrupted,
    load_policy,
    saved_config,
    train,
)
from agents.hyperparams import RECURRENT, default_file, read_entry
from agents.rundir import METADATA_KEYS, SCHEMA, check_files
from agents.train import selection_key
from agents.vec_env import FurutaSB3VecEnv
from furuta_gym.determinism import PINS
from furuta_gym.runinfo import provenance


def _no_temp_files(directory):
    return [p for p in directory.rglob("*.tmp")]


@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_each_algorithm_trains_saves_and_loads_the_same_actions(algo, tmp_path, kit):
    grab = kit.Grab()
    run_dir = train(kit.tiny_config(algo, tmp_path / algo, callbacks=[grab]))
    assert run_dir == tmp_path / algo
    for name in ("model.zip", "vecnormalize.pkl", "metadata.json", "hyperparams.yml"):
        assert (run_dir / name).is_file(), name
    assert _no_temp_files(run_dir) == []
    meta = json.loads((run_dir / "metadata.json").read_text())
    assert meta["status"] == "complete" and meta["algorithm"] == algo
    assert meta["timesteps_done"] >= 256

    # The live model (as it was saved, at the end of training) on the live statistics...
    live = grab.model
    live_norm = live.get_vec_normalize_env()
    obs = kit.sample_observations()
    expected, _ = live.predict(live_norm.normalize_obs(obs), deterministic=True)
    # ...and the loaded policy agree exactly.
    policy = load_policy(run_dir)
    actions, state = policy.predict(obs, deterministic=True)
    assert (state is None) == (algo not in RECURRENT)  # an LSTM returns its state
    assert actions.shape == (len(obs), 1) and actions.dtype == np.float32
    np.testing.assert_array_equal(actions, expected)
    single, _ = policy.predict(obs[0])
    assert single.shape == (1,)
    expected_single, _ = live.predict(live_norm.normalize_obs(obs[:1]), deterministic=True)
    np.testing.assert_array_equal(single, expected_single[0])
    # A real network: its actions depend on the observation.
    assert np.ptp(actions) > 0


def test_the_model_zip_alone_loads_with_sb3_and_the_stats_with_vecnormalize(tmp_path, kit):
    run_dir = train(kit.tiny_config("ppo", tmp_path / "run"))
    model = stable_baselines3.PPO.load(run_dir / "model.zip", device="cpu")
    venv = FurutaSB3VecEnv("FurutaHold-v0", 1)
    stats = VecNormalize.load(str(run_dir / "vecnormalize.pkl"), venv)
    stats.training = False
    obs = kit.sample_observations(16, seed=1)
    expected, _ = model.predict(stats.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(load_policy(run_dir).predict(obs)[0], expected)


def test_same_seed_same_agent_and_another_seed_another(tmp_path, kit):
    obs = kit.sample_observations()
    a = load_policy(train(kit.tiny_config("ppo", tmp_path / "a"))).predict(obs)[0]
    b = load_policy(train(kit.tiny_config("ppo", tmp_path / "b"))).predict(obs)[0]
    c = load_policy(train(kit.tiny_config("ppo", tmp_path / "c", seed=4))).predict(obs)[0]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_metadata_schema(tmp_path, kit):
    env_kwargs = {"angle_noise_std": 1e-3, "init_tilt": 0.04}
    run_dir = train(
        kit.tiny_config(
            "ppo",
            tmp_path / "run",
            env_kwargs=env_kwargs,
            eval_freq=128,
            checkpoint_freq=128,
            tensorboard=True,
        )
    )
    meta = json.loads((run_dir / "metadata.json").read_text())
    assert set(METADATA_KEYS) <= set(meta)
    assert meta["schema"] == SCHEMA
    assert meta["algorithm"] == "ppo" and meta["env_id"] == "FurutaHold-v0"
    assert meta["env_kwargs"] == env_kwargs
    assert meta["seed"] == 3 and meta["n_envs"] == 2
    assert meta["residual"] is None
    assert meta["timesteps"] == 256 and meta["timesteps_done"] == 256  # 4 rollouts of 2 x 32
    assert meta["wall_time_s"] > 0
    assert meta["steps_per_s"] == pytest.approx(256 / meta["wall_time_s"], rel=0.01)
    assert meta["control"] == {"dt": 0.01, "torque_limit": 0.2}
    # The hyperparameters are the file's entry with the overrides, and what ran: the budget,
    # the envs and the env options (not the file's n_timesteps), as in hyperparams.yml.
    entry, _ = read_entry(default_file("ppo"), "FurutaHold-v0")
    assert meta["hyperparams"] == {
        **entry,
        "n_steps": 32,
        "batch_size": 32,
        "n_epochs": 2,
        "n_timesteps": 256,
        "n_envs": 2,
        "env_kwargs": env_kwargs,
    }
    assert entry["n_timesteps"] != 256
    assert meta["hyperparams"] == read_entry(run_dir / "hyperparams.yml", "FurutaHold-v0")[0]
    assert meta["hyperparams_source"].endswith("ppo.yml#FurutaHold-v0")
    assert meta["normalize"]["norm_obs"] is True and meta["normalize"]["gamma"] == entry["gamma"]
    versions = meta["provenance"]["versions"]
    assert versions["stable-baselines3"] == stable_baselines3.__version__
    assert versions["torch"] and versions["gymnasium"] and versions["furuta-gym"]
    assert meta["provenance"]["git_commit"] == provenance()["git_commit"]
    assert meta["kernel_pins"] == {  # trained under the CPU-independent kernels
        "pinned": True,
        "variables": PINS,
        "torch_cpu_capability": "DEFAULT",
    }
    assert meta["config"]["algo"] == "ppo" and meta["config"]["seed"] == 3
    assert meta["files"] == {
        "model": "model.zip",
        "vecnormalize": "vecnormalize.pkl",
        "policy": "policy.json",
        "weights": "policy.pt",
    }
    assert set(meta["sha256"]) == {"model.zip", "vecnormalize.pkl", "policy.json", "policy.pt"}

    # Periodic evaluation with the project's metrics, the best model, checkpoints, TensorBoard.
    evaluations = json.loads((run_dir / "evaluations.json").read_text())
    assert [e["timesteps"] for e in evaluations] == [128, 256]
    for e in evaluations:
        assert set(furuta_gym.metrics.METRICS) <= set(e)
        assert e["episodes"] == 2 and 0 <= e["falls"] <= 2
    assert meta["evaluation"] == evaluations[-1]
    best = json.loads((run_dir / "best" / "metadata.json").read_text())
    assert best["status"] == "best"
    # best/ is the evaluation of smallest protocol key (falls, not held, ...), first on ties,
    # never the one of highest return.
    chosen = min(evaluations, key=selection_key)
    assert best["best"]["timesteps"] == chosen["timesteps"]
    assert best["best"]["protocol_score"] == chosen["protocol_score"]
    assert load_policy(run_dir / "best").metadata["timesteps_done"] == best["timesteps_done"]
    assert sorted(int(p.name) for p in (run_dir / "checkpoints").iterdir()) == [128, 256]
    assert list((run_dir / "tb").rglob("events.out.tfevents.*"))
    # The saved entry trains again with the zoo's format.
    again = read_entry(run_dir / "hyperparams.yml", "FurutaHold-v0")[0]
    assert again["n_steps"] == 32 and again["n_timesteps"] == 256
    assert again["env_kwargs"] == env_kwargs


def test_interrupt_saves_a_checkpoint_and_resume_continues(tmp_path, kit, monkeypatch):
    from agents.vec_env import FurutaSB3VecEnv
    from furuta_gym.seeds import TRAINING_SEEDS, training_seed

    seen: list[int] = []
    original = FurutaSB3VecEnv.seed

    def recording(self, seed=None):
        if seed is not None:
            seen.append(int(seed))
        return original(self, seed)

    monkeypatch.setattr(FurutaSB3VecEnv, "seed", recording)
    out = tmp_path / "run"
    config = kit.tiny_config("sac", out, timesteps=300, callbacks=[kit.InterruptAt(150)])
    with pytest.raises(TrainingInterrupted) as info:
        train(config)
    stopped = info.value.timesteps_done
    assert 150 <= stopped < 300 and info.value.run_dir == out
    checkpoint = info.value.checkpoint
    assert checkpoint == out / "checkpoints" / str(stopped)
    for name in ("model.zip", "vecnormalize.pkl", "replay_buffer.pkl", "metadata.json"):
        assert (checkpoint / name).is_file(), name
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "interrupted" and meta["timesteps_done"] == stopped
    assert load_policy(out).metadata["status"] == "interrupted"  # usable as it is
    assert _no_temp_files(out) == []
    # A new run in the same directory is refused: resume it or overwrite it.
    with pytest.raises(ConfigError, match="--resume"):
        train(kit.tiny_config("sac", out))

    probe = kit.Grab()
    resumed = dataclasses.replace(saved_config(out), resume=out, callbacks=[probe])
    assert train(resumed) == out
    # It went on from the checkpoint: same step count, same replay buffer (2 envs a row; the
    # step cut short in its callback was not stored).
    assert probe.start_timesteps == stopped
    assert stopped - 2 <= 2 * probe.start_buffer <= stopped
    after = json.loads((out / "metadata.json").read_text())
    assert after["status"] == "complete" and after["timesteps_done"] == 300
    assert after["wall_time_s"] > meta["wall_time_s"]
    assert after["created"] == meta["created"]
    # Old checkpoints keep their model but give their replay buffer up to the newest.
    assert not (checkpoint / "replay_buffer.pkl").exists()
    assert (out / "checkpoints" / "300" / "replay_buffer.pkl").is_file()
    # Nothing left to do: a second resume is an error.
    with pytest.raises(ConfigError, match="nothing to resume"):
        train(dataclasses.replace(saved_config(out), resume=out))
    # Every training env seed, before and after the resume, is in the reserved training
    # range (so never an evaluation episode's); the resume reseeds with the steps done.
    assert seen and all(s in TRAINING_SEEDS and s + 1 in TRAINING_SEEDS for s in seen)
    assert training_seed(3, 0) in seen and training_seed(3, stopped) in seen


class RecordLR(BaseCallback):
    """Records the optimizer's learning rate at the start of every rollout."""

    def __init__(self) -> None:
        super().__init__()
        self.lrs: list[float] = []

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        self.lrs.append(self.model.policy.optimizer.param_groups[0]["lr"])


def test_resume_keeps_the_learning_rate_schedule(tmp_path, kit):
    out = tmp_path / "run"
    overrides = {"n_steps": 32, "batch_size": 32, "n_epochs": 1, "learning_rate": "lin_1e-3"}
    config = kit.tiny_config("ppo", out, overrides=overrides, callbacks=[kit.InterruptAt(128)])
    with pytest.raises(TrainingInterrupted):
        train(config)  # rollouts of 2 x 32 steps: one update (at 64 steps), cut at 128
    # The second rollout was cut before its update: the checkpoint counts 64 trained steps.
    assert saved_config(out) and (out / "checkpoints" / "64").is_dir()
    probe = RecordLR()
    train(dataclasses.replace(saved_config(out), resume=out, callbacks=[probe]))
    assert probe.model._total_timesteps == 256 and probe.model.num_timesteps == 256
    # lr = 1e-3 x the remaining fraction of the whole run's budget at each update:
    # restored from the update at 64 steps, then the updates at 128 and 192 steps.
    expected = [1e-3 * (1 - 64 / 256), 1e-3 * (1 - 128 / 256), 1e-3 * (1 - 192 / 256)]
    assert probe.lrs == pytest.approx(expected)


def test_snapshot_is_atomic_when_saving_fails(tmp_path, kit):
    from agents.rundir import save_snapshot
    from agents.vec_env import FurutaSB3VecEnv

    model = stable_baselines3.PPO(
        "MlpPolicy", FurutaSB3VecEnv(n_envs=1), device="cpu", policy_kwargs={"net_arch": [4]}
    )
    meta = {"algorithm": "ppo", "n": 1}
    save_snapshot(tmp_path, model, None, meta)
    first = (tmp_path / "model.zip").read_bytes()

    def cut(f) -> None:
        f.write(b"second, cut")
        raise KeyboardInterrupt

    with torch.no_grad():
        for p in model.policy.parameters():
            p.add_(1.0)
    model.save = cut
    with pytest.raises(KeyboardInterrupt):
        save_snapshot(tmp_path, model, None, {**meta, "n": 2})
    assert (tmp_path / "model.zip").read_bytes() == first
    assert json.loads((tmp_path / "metadata.json").read_text())["n"] == 1
    assert _no_temp_files(tmp_path) == []
    # policy.json/policy.pt of the cut save are refused: they are not what metadata.json lists
    with pytest.raises(RunError, match="interrupted save mixed two snapshots"):
        check_files(tmp_path, json.loads((tmp_path / "metadata.json").read_text()), ("policy.pt",))


def test_bad_configs_raise_config_errors(tmp_path, kit):
    with pytest.raises(ConfigError, match="unknown algorithm"):
        train(dataclasses.replace(kit.tiny_config("ppo", tmp_path / "x"), algo="dqn"))
    with pytest.raises(ConfigError, match="unknown env"):
        train(kit.tiny_config("ppo", tmp_path / "x", env_id="CartPole-v1"))
    with pytest.raises(ConfigError, match="timesteps must be a positive integer"):
        train(kit.tiny_config("ppo", tmp_path / "x", timesteps=0))
    with pytest.raises(ConfigError, match="n_envs"):
        train(kit.tiny_config("ppo", tmp_path / "x", n_envs=0))
    with pytest.raises(ConfigError, match=r"bad env options.*speed"):
        train(kit.tiny_config("ppo", tmp_path / "x", env_kwargs={"speed": 1}))
    with pytest.raises(ConfigError, match="JSON"):
        train(kit.tiny_config("ppo", tmp_path / "x", env_kwargs={"params": object()}))
    with pytest.raises(ConfigError, match="unknown residual"):
        train(kit.tiny_config("ppo", tmp_path / "x", residual="pid"))
    with pytest.raises(ConfigError, match="rejected by PPO"):
        train(kit.tiny_config("ppo", tmp_path / "x", overrides={"n_steps": 32, "batch_size": 0}))
    with pytest.raises(ConfigError, match="no complete checkpoint"):
        (tmp_path / "empty").mkdir()
        train(kit.tiny_config("ppo", tmp_path / "x", resume=tmp_path / "empty"))
    assert not (tmp_path / "x").exists()  # nothing was written


def test_vecnormalize_statistics_are_frozen_at_evaluation(tmp_path, kit):
    run_dir = train(kit.tiny_config("ppo", tmp_path / "run"))
    policy = load_policy(run_dir)
    before = (policy.normalizer.mean.copy(), policy.normalizer.var.copy())
    obs = kit.sample_observations(32, seed=5) * 50  # far outside the training distribution
    first = policy.predict(obs)[0]
    for _ in range(3):
        policy.predict(obs)
    np.testing.assert_array_equal(policy.normalizer.mean, before[0])
    np.testing.assert_array_equal(policy.normalizer.var, before[1])
    np.testing.assert_array_equal(policy.predict(obs)[0], first)


def _tensorboard_tags(run_dir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for events in (run_dir / "tb").rglob("events.out.tfevents.*"):
        accumulator = EventAccumulator(str(events))
        accumulator.Reload()
        tags |= set(accumulator.Tags()["scalars"])
    return tags


def test_native_and_dummy_vec_envs_log_the_same_tensorboard_tags(tmp_path, kit):
    """The native VecEnv reports SB3's episode statistics, as the Monitor of Dummy does."""
    tags = {}
    for vec_env in ("native", "dummy"):
        config = kit.tiny_config(
            "ppo",
            tmp_path / vec_env,
            vec_env=vec_env,
            tensorboard=True,
            timesteps=128,
            env_kwargs={"max_episode_steps": 20},  # episodes end within the budget
        )
        tags[vec_env] = _tensorboard_tags(train(config))
    assert {"rollout/ep_rew_mean", "rollout/ep_len_mean"} <= tags["native"]
    assert tags["native"] == tags["dummy"]


def test_one_run_directory_scheme_for_train_and_compare():
    from pathlib import Path

    from agents import TrainConfig
    from experiments.pipeline import run_dir_for

    config = TrainConfig(algo="sac", env_id="FurutaNav-v0", seed=2)
    assert config.run_dir() == Path("runs/sac-FurutaNav-v0-seed2")
    assert run_dir_for(Path("runs"), "sac", "FurutaNav-v0", 2) == config.run_dir()
    residual = TrainConfig(algo="ppo", seed=0, residual="hinf").run_dir()
    assert residual == Path("runs/ppo-FurutaHold-v0-seed0-residual-hinf")
    assert run_dir_for(Path("runs"), "ppo", "FurutaHold-v0", 0, "hinf") == residual


class PoisonAt(BaseCallback):
    """Makes one weight NaN once ``steps`` env steps are done (a diverged update)."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.steps:
            with torch.no_grad():
                next(iter(self.model.policy.parameters())).view(-1)[0] = float("nan")
        return True


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_divergence_keeps_the_last_good_checkpoint(algo, tmp_path, kit):
    out = tmp_path / algo
    config = kit.tiny_config(algo, out, checkpoint_freq=64, callbacks=[PoisonAt(150)])
    with pytest.raises(TrainingDiverged) as info:
        train(config)
    assert info.value.checkpoint == out / "checkpoints" / "128"
    assert "last good checkpoint" in str(info.value) and "\n" not in str(info.value)
    assert sorted(int(d.name) for d in (out / "checkpoints").iterdir()) == [64, 128]
    assert not (out / "metadata.json").exists()
    action = load_policy(info.value.checkpoint).predict(kit.sample_observations(4))[0]
    assert np.all(np.isfinite(action))


def test_wall_clock_checkpoints_come_between_rollouts(tmp_path, kit):
    # every rollout start is "late" with a 1 ns period; on-policy: only trained steps
    run = train(kit.tiny_config("ppo", tmp_path / "run", checkpoint_seconds=1e-9))
    assert sorted(int(d.name) for d in (run / "checkpoints").iterdir()) == [64, 128, 192, 256]
    with pytest.raises(ConfigError, match="checkpoint_seconds"):
        train(kit.tiny_config("ppo", tmp_path / "x", checkpoint_seconds=-1.0))


def test_periodic_evaluation_on_the_swing_up_reads_its_seven_columns(tmp_path, kit):
    """FurutaSwingUp-v0 observes 7 columns (sin θ2, cos θ2 appended): training's periodic
    evaluation gives them to the live policy, as load_policy does later."""
    config = kit.tiny_config("ppo", tmp_path / "swingup", env_id="FurutaSwingUp-v0", eval_freq=128)
    run_dir = train(config)
    evaluations = json.loads((run_dir / "evaluations.json").read_text())
    assert [e["timesteps"] for e in evaluations] == [128, 256]
    assert all(e["episodes"] == 2 for e in evaluations)
    assert load_policy(run_dir).raw_size == 7
