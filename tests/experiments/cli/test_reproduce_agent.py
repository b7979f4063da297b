"""Shipped agents record the portable command that made them; `furuta reproduce --agent`
retrains from it and compares (the full-budget reproduction is benchmarks/reproduce_agents.py)."""

from __future__ import annotations

import getpass
import json
import shlex
import socket
from pathlib import Path

import pytest

from agents.config import PROJECT_ROOT, TrainConfig, project_file
from agents.hyperparams import default_file, resolve
from agents.pretrained import ship, shipped
from experiments.cli import main
from experiments.cli.reproduce_agent import recorded_config, reproduce

SHIPPED = [p for paths in shipped().values() for p in paths]

TINY = [
    "--n-envs", "2", "--timesteps", "256",
    "--override", "n_steps=32", "batch_size=32", "n_epochs=2",
    "--no-progress-bar", "--no-tensorboard", "--eval-freq", "128", "--eval-episodes", "3",
]  # fmt: skip


def _strings(value):
    if isinstance(value, str):
        yield value
    elif isinstance(value, dict):
        for k, v in value.items():
            yield k
            yield from _strings(v)
    elif isinstance(value, list):
        for v in value:
            yield from _strings(v)


def _machine_names() -> list[str]:
    names = [str(p) for p in (Path.home(), PROJECT_ROOT) if len(p.parts) > 1]
    for name in (socket.gethostname(), getpass.getuser()):
        if len(name) >= 4:  # a short generic name ("ci", "abc") could be any word
            names.append(name)
    return names


def _path_free(meta: dict) -> list[str]:
    """The strings of a metadata file that name a machine: absolute paths, the home or
    project directory, the host or user name."""
    bad = []
    for text in _strings(meta):
        if text.startswith(("/", "~", "\\")) or (len(text) > 2 and text[1:3] in (":\\", ":/")):
            bad.append(text)
        elif any(name in text for name in _machine_names()):
            bad.append(text)
        elif text.startswith("furuta ") and any(p.startswith("/") for p in shlex.split(text)):
            bad.append(text)  # an absolute path inside a command line
    return bad


def test_there_are_shipped_agents_and_no_cut_short_ones():
    names = set(shipped())
    assert {"ppo-residual-lqr", "ppo-residual-swingup"} <= names
    assert {"ppo-residual-lqg-track", "ppo-residual-swingup3"} <= names  # issue 24, 5 seeds each
    assert "ppo" not in names  # the cut-short plain-PPO snapshots are gone
    assert len(SHIPPED) == 16


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_each_shipped_metadata_is_path_free_and_complete(path):
    meta = json.loads((path / "metadata.json").read_text(encoding="utf-8"))
    assert _path_free(meta) == []
    # a complete run, or the best/ snapshot of one (its curve reaches the full budget)
    assert meta["status"] in ("complete", "best")
    assert meta["timesteps"] > 0
    if meta["status"] == "complete":
        assert meta["timesteps_done"] >= meta["timesteps"]
    else:
        curve = json.loads((path / "evaluations.json").read_text(encoding="utf-8"))
        assert curve[-1]["timesteps"] >= meta["timesteps"] >= meta["timesteps_done"]
    recipe, _, entry = meta["hyperparams_source"].partition("#")
    assert recipe.startswith("agents/hyperparams/") and recipe.endswith(".yml")
    assert (PROJECT_ROOT / recipe).is_file() and entry == meta["env_id"]
    assert meta["config"]["out"] is None
    argv = shlex.split(meta["command"])
    assert argv[:2] == ["furuta", "train"]
    for flag, value in (
        ("--hyperparams", recipe),
        ("--env", meta["env_id"]),
        ("--seed", str(meta["seed"])),
        ("--timesteps", str(meta["timesteps"])),  # the full budget
    ):
        assert argv[argv.index(flag) + 1] == value, flag
    assert path.name.endswith(f"-seed{meta['seed']}")


def _effective(config: TrainConfig, default: Path) -> dict:
    """What decides the training, from a config: the entry as it runs and every option."""
    hp = resolve(config.algo, config.env_id, config.hyperparams or default, config.overrides)
    timesteps = config.timesteps if config.timesteps is not None else hp.n_timesteps
    entry = {**hp.raw, "n_timesteps": timesteps, "n_envs": config.n_envs or hp.n_envs}
    env_kwargs = {**hp.env_kwargs, **config.env_kwargs}
    if env_kwargs:
        entry["env_kwargs"] = env_kwargs
    kept = {
        k: v
        for k, v in config.to_dict().items()
        if k not in ("hyperparams", "overrides", "env_kwargs", "timesteps", "n_envs")
        and k not in ("out", "resume", "overwrite", "progress_bar", "verbose")
    }
    return {"entry": json.loads(json.dumps(entry)), **kept}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_each_recorded_command_parses_into_the_config_that_trained(path):
    """The train command's own parser reads the recorded command back into the run's
    configuration: the same entry as it ran (metadata's hyperparams) and every option."""
    meta = json.loads((path / "metadata.json").read_text(encoding="utf-8"))
    parsed = recorded_config(meta)
    recipe = PROJECT_ROOT / meta["hyperparams_source"].partition("#")[0]
    assert project_file(parsed.hyperparams) == recipe
    saved = TrainConfig.from_dict(meta["config"])
    mine = _effective(parsed, recipe)
    assert mine == _effective(saved, recipe)
    assert mine["entry"] == meta["hyperparams"]
    assert mine["entry"]["n_timesteps"] == meta["timesteps"]


def test_train_records_a_portable_command_that_parses_back(tmp_path, monkeypatch):
    """The writer: an absolute --out is not recorded, the recipe is relative to the
    project, and the command means the same run."""
    out = tmp_path / "run"
    noisy = ["--env-kwargs", "angle_noise_std=0.001", "commands='pulses'"]
    argv = ["train", "--algo", "ppo", "--env", "FurutaNav-v0", "--seed", "3", *noisy]
    assert main([*argv, "--out", str(out), *TINY]) == 0
    meta = json.loads((out / "metadata.json").read_text(encoding="utf-8"))
    assert _path_free(meta) == []
    assert meta["config"]["out"] is None
    assert meta["hyperparams_source"] == "agents/hyperparams/ppo.yml#FurutaNav-v0"
    parsed = recorded_config(meta)
    assert parsed.env_kwargs == {"angle_noise_std": 0.001, "commands": "pulses"}
    assert parsed.seed == 3 and parsed.timesteps == 256 and parsed.n_envs == 2
    assert parsed.overrides == {"n_steps": 32, "batch_size": 32, "n_epochs": 2}
    saved = TrainConfig.from_dict(meta["config"])
    assert _effective(parsed, default_file("ppo")) == _effective(saved, default_file("ppo"))
    # a relative --out is kept as given
    monkeypatch.chdir(tmp_path)
    assert main(["train", "--algo", "ppo", "--out", "rel/run", *TINY]) == 0
    meta = json.loads((tmp_path / "rel/run/metadata.json").read_text(encoding="utf-8"))
    assert meta["config"]["out"] == "rel/run"


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["--agent", "nope"],
            "no shipped agent 'nope'; shipped: ppo-residual-lqg-track (seeds 0, 1, 2, 3, 4); "
            "ppo-residual-lqr (seeds 0, 1, 2)",
        ),
        (["--agent", "ppo-residual-lqr", "--seed", "9"], "has no seed 9; shipped seeds: 0, 1, 2"),
        (["--agent", "ppo-residual-lqr", "--plot", "x.png"], "--plot: not with --agent"),
    ],
)
def test_reproduce_agent_bad_input_exits_2_listing_the_shipped(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_reproduce_retrains_identically_and_reports_a_difference(tmp_path, monkeypatch, capsys):
    """On a tiny budget: the recorded command retrains the same bytes; a different run (a
    shorter budget) differs, and the nominal scenarios' means of both are printed."""
    monkeypatch.chdir(tmp_path)
    assert main(["train", "--algo", "ppo", "--seed", "1", "--out", "run", *TINY]) == 0
    ship("tiny", [tmp_path / "run"], tmp_path / "pretrained")
    capsys.readouterr()
    same = reproduce("tiny", 1, directory=tmp_path / "pretrained")
    assert [o.identical for o in same] == [True] and same[0].differences == []
    assert "tiny-seed1: identical (policy.pt SHA-256" in capsys.readouterr().out

    other = reproduce("tiny", None, directory=tmp_path / "pretrained", timesteps=128, episodes=1)
    assert [o.identical for o in other] == [False]
    rows = other[0].differences
    assert {s for s, _, _, _ in rows} == {"hold", "pulses", "operator"}
    assert any(m == "rms_theta2" and x != y for _, m, x, y in rows)
    printed = capsys.readouterr().out
    assert "tiny-seed1: DIFFERENT policy.pt" in printed and "rms_theta2" in printed


def test_a_shipped_best_snapshot_is_compared_with_the_retrained_best(tmp_path, monkeypatch):
    """A seed shipped from a run's best/ (status "best") reproduces against the new run's best/,
    not its final model."""
    monkeypatch.chdir(tmp_path)
    assert main(["train", "--algo", "ppo", "--seed", "2", "--out", "run", *TINY]) == 0
    best = tmp_path / "run" / "best"
    assert json.loads((best / "metadata.json").read_text(encoding="utf-8"))["status"] == "best"
    ship("tinybest", [best], tmp_path / "pretrained")
    same = reproduce("tinybest", 2, directory=tmp_path / "pretrained")
    assert [o.identical for o in same] == [True]


@pytest.mark.parametrize(
    "meta, message",
    [
        ({}, "records no command"),
        ({"command": "rm -rf runs"}, "is not `furuta train ...`"),
        ({"command": "furuta train --algo nope"}, "invalid choice: 'nope'"),
        ({"command": "furuta train --algo ppo --env-kwargs x"}, "--env-kwargs expects key=value"),
    ],
)
def test_a_recorded_command_that_is_not_a_train_command_is_refused(meta, message):
    with pytest.raises(ValueError, match=message):
        recorded_config(meta)
