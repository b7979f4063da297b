"""furuta tune: validation seeds, bad input (exit 2), and two workers sharing one journal."""

from __future__ import annotations

import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import optuna
import pytest

from agents.hyperparams import resolve
from experiments.cli import main
from experiments.cli.tune import evaluation_seeds, validation_sets
from experiments.protocol.scenarios import SCENARIOS

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("env_id", ["FurutaHold-v0", "FurutaNav-v0"])
def test_validation_sets_are_the_main_scenarios_on_their_own_seeds(env_id):
    sets = validation_sets(env_id)
    names = {"FurutaHold-v0": ["hold"], "FurutaNav-v0": ["pulses", "operator"]}[env_id]
    assert [v.name for v in sets] == [f"{n}-validation" for n in names]
    for v in sets:
        scenario = SCENARIOS[v.name.removesuffix("-validation")]
        assert v.options == dict(scenario.options) and v.env_id == scenario.env_id
        for s in SCENARIOS.values():  # no evaluation episode is a validation episode
            assert not set(v.seeds) & set(s.episode_seeds()), s.name
    assert len(evaluation_seeds()) == len(SCENARIOS)


def _args(tmp_path: Path, *extra: str) -> list[str]:
    """The tiny study of executor_case.tune_arguments (shared with the Ray test), and more."""
    from executor_case import tune_arguments

    return [*tune_arguments(tmp_path), *extra]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--trials", "0"], "must be positive"),
        (["--timesteps", "x"], "expected an integer"),
        (["--out", "best.txt"], "--out must be a .yml"),
        (["--resume"], "no study"),
        (["--storage", "nosuchdialect://db"], "cannot open storage"),
        (["--timesteps", "1"], "at least n_evaluations"),
        (["--env-kwargs", "bogus=1"], "bogus"),
    ],
)
def test_bad_input_exits_2(tmp_path, capsys, extra, message):
    with pytest.raises(SystemExit) as exc:
        main(_args(tmp_path, *extra))
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_unknown_algorithm_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["tune", "--algo", "dqn"])
    assert exc.value.code == 2


def test_two_workers_share_one_journal_and_run_each_trial_once(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = [sys.executable, "-m", "experiments.cli", *_args(tmp_path, "--trials", "4")]
    done = subprocess.run(
        [*args, "--n-jobs", "2"], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "4 trials finished" in done.stdout
    storage = optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(tmp_path / "study.journal"))
    )
    study = optuna.load_study(study_name="ppo-FurutaHold-v0", storage=storage)
    trials = study.get_trials()
    finished = [t for t in trials if t.state.is_finished() and t.state.name != "FAIL"]
    assert len(finished) == 4
    # Every trial that trained was run by exactly one worker, once; surplus asks sampled nothing.
    ran = [t for t in trials if "worker" in t.user_attrs]
    assert len(ran) == 4 and {t.number for t in ran} == {t.number for t in finished}
    assert all(not t.params for t in trials if "worker" not in t.user_attrs)
    assert len({t.user_attrs["worker"]["pid"] for t in ran}) <= 2
    assert Counter(t.state.name for t in ran)["RUNNING"] == 0
    # The best trial's entry was written in zoo format and reads as furuta train reads it.
    hp = resolve("ppo", "FurutaHold-v0", tmp_path / "best.yml")
    assert hp.n_envs == 2 and hp.n_timesteps == 640


def test_a_swing_up_study_validates_on_the_swing_up_task(tmp_path, capsys):
    """FurutaSwingUp-v0: validation on the swingup scenario's options, seeds apart from every
    swing-up scenario, scored by the swing-up protocol."""
    import yaml

    from experiments.protocol.scenarios import SWINGUP_SCENARIOS

    (sets,) = [validation_sets("FurutaSwingUp-v0")]
    assert [v.name for v in sets] == ["swingup-validation"] and sets[0].episodes == 10
    for s in SWINGUP_SCENARIOS.values():
        assert not set(sets[0].seeds) & set(s.episode_seeds()), s.name
    assert len(evaluation_seeds("FurutaSwingUp-v0")) == len(SWINGUP_SCENARIOS)
    argv = _args(tmp_path)
    base = tmp_path / "base.yml"
    base.write_text(
        yaml.safe_dump({"FurutaSwingUp-v0": yaml.safe_load(base.read_text())["FurutaHold-v0"]})
    )
    assert main([*argv, "--env", "FurutaSwingUp-v0", "--trials", "1"]) == 0
    out = capsys.readouterr().out
    assert "not swung up 1" in out  # 128 steps do not swing up
    assert "FurutaSwingUp-v0" in yaml.safe_load((tmp_path / "best.yml").read_text())
