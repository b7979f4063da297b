"""agents.tune: the validation score, the seeds, the search spaces, storage and the written file."""

from __future__ import annotations

import math
import os
import socket

import optuna
import pytest
import yaml

from agents import ConfigError, load_policy, train
from agents.config import TrainConfig
from agents.hyperparams import resolve
from agents.tune import (
    REFERENCE,
    SAMPLERS,
    VALIDATION_SEED,
    TuneConfig,
    ValidationSet,
    _base_entry,
    _fail_stale,
    episode_cost,
    tune,
    validation_score,
)

HOLD = ValidationSet("hold-validation", "FurutaHold-v0", {}, 1, VALIDATION_SEED)


def _metrics(fell=0.0, held=None, steady=0.1, rms_tracking=math.nan, torque=0.004, rms=None):
    return {
        "fell": fell,
        "rms_theta2": (20.05 if fell else 0.2) if rms is None else rms,
        "held": float(not fell) if held is None else held,
        "navigated": float(not fell) if held is None else held,  # no commands: as held
        "steady_rms_theta2": steady,
        "rms_tracking": rms_tracking,
        "rms_torque": math.nan if fell else torque,
    }


def test_cost_is_one_half_at_the_reference_and_one_for_a_fall():
    assert episode_cost(_metrics()) == pytest.approx(0.5)
    nav = _metrics(rms_tracking=REFERENCE["rms_tracking"])
    assert episode_cost(nav) == pytest.approx(0.5)
    assert episode_cost(_metrics(fell=1.0, steady=0.0)) == pytest.approx(1.0, abs=1e-3)
    # A later fall (less of the horizon counted at θ2_lim) costs less, never below 0.5.
    late = episode_cost(_metrics(fell=1.0, rms=12.0))
    assert 0.5 < late < episode_cost(_metrics(fell=1.0, rms=19.0)) <= 1.0
    assert 0 <= episode_cost(_metrics(steady=15.0, torque=0.2)) < 1


def test_falls_first_then_held_then_the_cost():
    # Survivors with awful metrics, none held, beat one fall among perfect survivors.
    awful = [_metrics(held=0.0, steady=15.0, torque=0.2, rms_tracking=180.0)] * 5
    perfect = [_metrics(steady=0.0, torque=0.0)] * 4 + [_metrics(fell=1.0, steady=0.0)]
    a, b = validation_score(awful), validation_score(perfect)
    assert a["falls"] == 0 and a["not_held"] == 5
    assert b["falls"] == 1 and b["fall_rate"] == pytest.approx(0.2) and b["not_held"] == 1
    assert a["score"] > b["score"]
    # One more episode not held scores worse than any cost.
    cycle = validation_score([_metrics(steady=0.0, torque=0.0)] * 4 + [_metrics(held=0.0)])
    costly = validation_score([_metrics(steady=0.9, torque=0.2)] * 5)
    assert costly["score"] > cycle["score"]
    # A fall never helps: a fallen episode with tiny metrics costs more than any survivor.
    fallen_small = validation_score([_metrics(fell=1.0, steady=0.01, rms=0.5)])
    assert fallen_small["score"] < validation_score(awful[:1])["score"]
    # Among equal falls and holds, better metrics score higher.
    better = validation_score([_metrics(steady=0.05)] * 5)
    assert better["score"] > validation_score([_metrics(steady=0.3)] * 5)["score"]
    # Among policies that all fall, the one falling later scores higher.
    early = validation_score([_metrics(fell=1.0, rms=19.5)] * 3)
    assert validation_score([_metrics(fell=1.0, rms=10.0)] * 3)["score"] > early["score"]
    with pytest.raises(ValueError):
        validation_score([])


def test_on_the_operator_task_an_episode_not_navigated_scores_like_one_not_held():
    # protocol v3: held but the disk ran away (not navigated) costs a whole episode.
    steers = [_metrics(rms_tracking=20.0)] * 5
    away = [_metrics(rms_tracking=20.0)] * 4 + [{**_metrics(rms_tracking=70.0), "navigated": 0.0}]
    a, b = validation_score(steers), validation_score(away)
    assert b["not_held"] == 0 and b["not_navigated"] == 1 and b["navigated_rate"] == 0.8
    assert a["score"] - b["score"] > 1.0  # more than any difference of cost


def _config(tmp_path, **changes):
    fields = {
        "algo": "ppo",
        "validation": (HOLD,),
        "n_trials": 2,
        "timesteps": 128,
        "n_evaluations": 2,
        "storage": f"sqlite:///{tmp_path / 'tune.db'}",
        "out": tmp_path / "best.yml",
        "hyperparams": _tiny_base(tmp_path),
        "n_startup_trials": 1,
        "progress_bar": False,
    }
    fields.update(changes)
    return TuneConfig(**fields)


def _tiny_base(tmp_path):
    path = tmp_path / "base.yml"
    entry = {
        "n_timesteps": 640,
        "policy": "MlpPolicy",
        "n_envs": 2,
        "normalize": "dict(norm_obs=True, norm_reward=True)",
        "n_steps": 64,
        "batch_size": 64,
    }
    path.write_text(yaml.safe_dump({"FurutaHold-v0": entry}))
    return path


@pytest.mark.parametrize(
    ("validation", "changes", "what"),
    [
        (ValidationSet("v", "FurutaHold-v0", {}, 5, 3), {"seed": 2}, "training envs"),
        (ValidationSet("v", "FurutaHold-v0", {}, 5, 10_002), {}, "periodic evaluation"),
        (HOLD, {"forbidden_seeds": [range(VALIDATION_SEED, VALIDATION_SEED + 1)]}, "evaluation"),
    ],
)
def test_validation_seeds_must_meet_no_other_seed(tmp_path, validation, changes, what):
    config = _config(tmp_path, validation=(validation,), **changes)
    with pytest.raises(ConfigError, match=what):
        config.validate()
    twice = _config(tmp_path, validation=(HOLD, HOLD))
    with pytest.raises(ConfigError, match="overlaps the seeds of validation set"):
        twice.validate()
    _config(tmp_path).validate()  # the default set is fine


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"algo": "dqn"}, "unknown algorithm"),
        ({"n_trials": 0}, "n_trials"),
        ({"timesteps": 1}, "at least n_evaluations"),
        ({"sampler": "grid"}, "unknown sampler"),
        ({"validation": ()}, "no validation set"),
        ({"residual": "pid"}, "unknown residual base 'pid'"),
        ({"residual": "swingup"}, "does not fit FurutaHold-v0"),
    ],
)
def test_bad_configs_are_refused(tmp_path, changes, message):
    with pytest.raises(ConfigError, match=message):
        _config(tmp_path, **changes).validate()


@pytest.mark.parametrize("algo", sorted(SAMPLERS))
def test_every_sampled_entry_is_a_valid_zoo_entry(algo, tmp_path):
    """Random draws of each search space, laid over the shipped entry, read as the trainer does."""
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    config = TuneConfig(algo=algo, validation=(HOLD,))
    n_envs = resolve(algo, "FurutaHold-v0").n_envs
    for k in range(6):
        trial = study.ask()
        sampled = SAMPLERS[algo](trial, n_envs, 20_000)
        yaml.safe_dump(sampled)  # plain values only
        path = tmp_path / f"{k}.yml"
        entry = _base_entry(config, sampled)
        path.write_text(yaml.safe_dump({"FurutaHold-v0": entry}))
        hp = resolve(algo, "FurutaHold-v0", path)
        for key in sampled.keys() - {"noise_type", "noise_std"}:
            assert key in hp.algo_kwargs, key
        if "batch_size" in sampled and "n_steps" in sampled:
            assert sampled["batch_size"] <= sampled["n_steps"] * n_envs
        study.tell(trial, 0.0)


def test_a_study_writes_a_file_furuta_train_reads(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    config = _config(tmp_path)
    result = tune(config)
    assert result.finished == 2 and result.failed == 0
    assert result.best_number is not None and math.isfinite(result.best_score)
    study = optuna.load_study(study_name=config.name, storage=config.storage)
    assert result.best_score == study.best_value
    best = study.best_trial
    # Each trial was scored n_evaluations times, at the same steps (what the pruner compares).
    assert sorted(best.intermediate_values) == [64, 128]
    assert best.user_attrs["falls"] <= 1 and best.user_attrs["worker"]["pid"] == os.getpid()
    # The file: the base entry with the best trial's values, and the base budget.
    written = yaml.safe_load(config.out_path.read_text())["FurutaHold-v0"]
    assert written == result.hyperparams
    assert written["n_timesteps"] == 640 and written["n_envs"] == 2
    for key, value in best.user_attrs["hyperparams"].items():
        assert written[key] == value
    header = config.out_path.read_text().splitlines()
    assert "validation score" in header[1]
    # The command names the file as a run records it (relative to the working directory
    # here), not by this machine's absolute path.
    assert header[5].startswith("# Train it: furuta train --algo ppo --env FurutaHold-v0 ")
    assert header[5].endswith(" --hyperparams best.yml") and str(tmp_path) not in header[5]
    # ...trains unchanged.
    run = train(
        TrainConfig(
            algo="ppo",
            hyperparams=config.out_path,
            timesteps=128,
            out=tmp_path / "run",
            progress_bar=False,
            tensorboard=False,
            eval_freq=0,
            checkpoint_freq=0,
        )
    )
    # (metadata records the entry as it ran: the budget is --timesteps')
    assert load_policy(run).metadata["hyperparams"] == {**written, "n_timesteps": 128}

    # The study exists now: a second start must say --resume; a resume continues it.
    with pytest.raises(ConfigError, match="--resume"):
        tune(config)
    more = tune(_config(tmp_path, n_trials=3, resume=True))
    assert more.finished == 3
    # A resumed study with other settings is refused.
    with pytest.raises(ConfigError, match="timesteps"):
        tune(_config(tmp_path, resume=True, timesteps=256))
    with pytest.raises(ConfigError, match="no study"):
        tune(_config(tmp_path, resume=True, study_name="other"))


def test_a_killed_workers_trial_is_failed_and_queued_again():
    study = optuna.create_study()
    dead = study.ask({"x": optuna.distributions.FloatDistribution(0, 1)})
    dead.set_user_attr("worker", {"host": socket.gethostname(), "pid": 2**22 + 12345})
    live = study.ask()
    live.set_user_attr("worker", {"host": socket.gethostname(), "pid": os.getpid()})
    assert _fail_stale(study) == 1
    states = {t.number: t.state for t in study.get_trials()}
    assert states[dead.number] == optuna.trial.TrialState.FAIL
    assert states[live.number] == optuna.trial.TrialState.RUNNING
    waiting = study.get_trials(states=(optuna.trial.TrialState.WAITING,))
    assert len(waiting) == 1 and waiting[0].user_attrs["retry_of"] == dead.number


def test_a_trial_the_pruner_stops_is_pruned_at_its_evaluation(tmp_path, monkeypatch):
    """The periodic validation reports to Optuna and stops the trial when its pruner says so."""
    monkeypatch.chdir(tmp_path)
    asked = []

    def should_prune(self):
        asked.append(self.number)
        return True

    monkeypatch.setattr(optuna.trial.Trial, "should_prune", should_prune)
    result = tune(_config(tmp_path, n_trials=2, n_startup_trials=0))
    assert result.finished == 2 and result.pruned == 2 and result.best_number is None
    assert not (tmp_path / "best.yml").exists()
    study = optuna.load_study(study_name="ppo-FurutaHold-v0", storage=_config(tmp_path).storage)
    for t in study.get_trials():
        assert t.state == optuna.trial.TrialState.PRUNED
        assert list(t.intermediate_values) == [64]  # stopped at the first of 2 evaluations
    assert asked == [0, 1]


@pytest.mark.parametrize(
    "options",
    [{"mask_theta1": True, "history": 2}, {"history": 2, "command_filter": 0.5}],
)
def test_a_trial_with_a_history_entry_is_validated_on_raw_observations(
    tmp_path, monkeypatch, options
):
    """An entry whose env_kwargs ask for mask_theta1 and history (as the shipped Nav recipe),
    or a filtered command: the validation gives the live policy raw observations and the
    policy builds the history (and the filter, at the env's control period) itself."""
    monkeypatch.chdir(tmp_path)
    doc = yaml.safe_load(_tiny_base(tmp_path).read_text())
    doc["FurutaHold-v0"]["env_kwargs"] = dict(options)
    base = tmp_path / "history.yml"
    base.write_text(yaml.safe_dump(doc))
    result = tune(_config(tmp_path, hyperparams=base, n_trials=1))
    assert result.finished == 1 and result.failed == 0 and math.isfinite(result.best_score)
    assert result.hyperparams["env_kwargs"] == options


def test_a_residual_study_trains_and_validates_the_base_plus_the_network(tmp_path, monkeypatch):
    """--residual lqg: the trials train on the wrapper and are validated as lqg + network, so
    a tiny trial scores as lqg does (no fall); the study remembers the base."""
    from agents import policy as policy_module

    monkeypatch.chdir(tmp_path)
    seen = []

    real = policy_module.LoadedPolicy

    def spy(model, normalization, residual, *args, **kwargs):
        seen.append(residual)
        return real(model, normalization, residual, *args, **kwargs)

    monkeypatch.setattr(policy_module, "LoadedPolicy", spy)
    result = tune(_config(tmp_path, n_trials=1, residual="lqg"))
    assert result.finished == 1 and result.failed == 0 and math.isfinite(result.best_score)
    assert seen and all(getattr(r, "name", None) == "lqg" for r in seen)
    # The written file's command trains the same residual (the base is not in the entry).
    train_it = [line for line in result.out.read_text().splitlines() if "Train it" in line]
    assert train_it and " --residual lqg --hyperparams " in train_it[0]
    with pytest.raises(ConfigError, match="residual"):  # a resumed study must keep its base
        tune(_config(tmp_path, n_trials=2, resume=True))


def _swing(up=1.0, fell=0.0, t_up=2.8, work=1.9, uptime=0.7):
    return {
        "swung_up": up,
        "fell": fell,
        "held": 0.0,
        "navigated": 0.0,
        "rms_tracking": math.nan,
        "steady_rms_theta2": 20.0,
        "time_to_upright": t_up if up else math.nan,
        "work": math.nan if fell else work,
        "uptime": uptime,
    }


def test_swing_up_validation_scores_swung_up_first_then_falls_then_the_cost():
    from agents.tune import SWINGUP_REFERENCE, swingup_episode_cost

    ref = _swing(t_up=SWINGUP_REFERENCE["time_to_upright"], work=SWINGUP_REFERENCE["work"])
    assert swingup_episode_cost(ref) == pytest.approx(0.25)  # half of the survivors' 0.5
    assert swingup_episode_cost(_swing(up=0.0, uptime=0.0)) == pytest.approx(1.0)
    # Not swung up: being up longer (late) costs less, never below a swing-up's cost.
    assert 0.5 < swingup_episode_cost(_swing(up=0.0, uptime=0.3)) < 1.0
    slow = [_swing(t_up=7.9, work=9.0)] * 4
    stuck = [_swing(t_up=1.0, work=0.1)] * 3 + [_swing(up=0.0, uptime=0.9)]
    a, b = validation_score(slow, "swingup"), validation_score(stuck, "swingup")
    assert a["not_swung_up"] == 0 and b["not_swung_up"] == 1 and a["score"] > b["score"]
    assert b["swung_up_rate"] == pytest.approx(0.75)
    # A fall (the cable) is never swung up, and with as many swung up it scores worse.
    cable = [_swing(t_up=1.0, work=0.1)] * 3 + [_swing(up=0.0, fell=1.0, uptime=0.9)]
    assert validation_score(cable, "swingup")["score"] < b["score"]
    fast = validation_score([_swing(t_up=2.0, work=1.0)] * 4, "swingup")
    assert fast["score"] > a["score"] and fast["falls"] == 0
