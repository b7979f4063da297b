import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.cli import main
from furuta_gym.metrics import METRICS


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    """Two tiny PPO runs (two training seeds) on FurutaHold-v0."""
    from agents import TrainConfig, train

    root = tmp_path_factory.mktemp("runs")
    dirs = []
    for seed in (0, 1):
        config = TrainConfig(
            algo="ppo",
            env_id="FurutaHold-v0",
            timesteps=128,
            n_envs=2,
            overrides={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
            seed=seed,
            out=root / f"ppo-{seed}",
            progress_bar=False,
            eval_freq=0,
            checkpoint_freq=0,
            tensorboard=False,
        )
        dirs.append(train(config))
    return dirs


def test_evaluate_writes_results_for_baselines_and_a_multi_seed_agent(tmp_path, tiny_runs, capsys):
    out = tmp_path / "eval"
    agent = "ppo=" + ",".join(str(d) for d in tiny_runs)
    argv = ["evaluate", "--policy", "hinf", "--policy", "zero", "--policy", agent]
    argv += ["--scenario", "hold", "--scenario", "m_w@+20%", "--episodes", "3"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "hold: FurutaHold-v0" in text and "wrote" in text

    doc = json.loads((out / "results.json").read_text())
    assert doc["schema"] == "furuta-gym/results/3" and doc["schema_version"] == 3
    validate_against_the_schema(doc)
    assert doc["statistics"]["nav_bound_deg"] == 25.0
    assert doc["metrics"]["navigated"]["worse"] == "lower"
    assert doc["provenance"]["versions"]["numpy"] and "git_commit" in doc["provenance"]
    assert doc["statistics"]["baseline"] == "hinf" and "same episode seeds" in doc["fairness"]
    assert set(doc["scenarios"]) == {"hold", "m_w@+20%"}
    assert doc["scenarios"]["m_w@+20%"]["options"]["params"]["m_w"] == pytest.approx(0.0216)
    assert doc["scenarios"]["hold"]["episodes_run"] == 3
    runs = doc["policies"]["ppo"]["runs"]
    assert [r["metadata"]["seed"] for r in runs] == [0, 1]
    rows = doc["summary"]
    assert len(rows) == 3 * 2 * len(METRICS)
    by = {(r["policy"], r["scenario"], r["metric"]): r for r in rows}
    zero_fell = by[("zero", "hold", "fell")]
    assert zero_fell["mean"] == 1.0 and zero_fell["cvar10"] == 1.0 and zero_fell["n"] == 3
    assert by[("hinf", "hold", "rms_theta2")]["ratio"] is None  # no ratio to itself
    z = by[("zero", "hold", "rms_theta2")]
    assert z["ratio"] == pytest.approx(z["mean"] / by[("hinf", "hold", "rms_theta2")]["mean"])
    assert z["ratio_low"] <= z["ratio"] <= z["ratio_high"] and z["ratio"] > 1  # worse
    assert z["ci_low"] <= z["mean"] <= z["ci_high"]
    assert z["paired"]["hinf"]["losses"] == 3 and z["paired"]["hinf"]["better"] == "lower"
    # zero falls at once: no tracking or effort value, and no ratio on those.
    assert by[("zero", "hold", "rms_torque")]["n_valid"] == 0
    assert by[("zero", "hold", "rms_torque")]["ratio"] is None
    # The untrained ppo falls like zero: both rank below hinf, which is decidedly better.
    entries = doc["leaderboard"]["entries"]
    assert entries[0]["policy"] == "hinf" and not entries[1]["tied_with_above"]
    assert entries[0]["p_better_than_next"] >= 0.95
    ppo = by[("ppo", "hold", "rms_theta2")]
    assert ppo["n"] == 6 and len(ppo["seed_means"]) == 2 and ppo["sources"] == 2
    # protocol v3: navigated is a rate (Wilson) like held, equal to it without commands
    nav, held = by[("hinf", "hold", "navigated")], by[("hinf", "hold", "held")]
    assert nav["mean"] == held["mean"] and nav["ci_method"] == held["ci_method"]
    ppo_entry = next(e for e in entries if e["policy"] == "ppo")
    assert len(ppo_entry["seed_success_rates"]) == 2
    assert ppo_entry["worst_seed_success_rate"] == min(ppo_entry["seed_success_rates"])
    assert entries[0]["seed_success_rates"] is None  # a baseline: one source
    assert by[("hinf", "hold", "rms_tracking")]["mean"] is None  # NaN -> null

    with open(out / "results.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(rows) and table[0]["policy"] == "hinf"
    zero_rms = next(t for t in table if t["policy"] == "zero" and t["metric"] == "rms_theta2")
    assert zero_rms["vs_hinf_losses"] == "3" and zero_rms["vs_lqr_diff"] == ""
    with open(out / "episodes.csv", newline="") as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) == (1 + 1 + 2) * 2 * 3  # sources × scenarios × episodes
    hinf_hold = [e for e in episodes if e["policy"] == "hinf" and e["scenario"] == "hold"]
    assert [e["seed"] for e in hinf_hold] == ["100000", "100001", "100002"]
    # Every source played the same episode seeds.
    ppo_seeds = {e["seed"] for e in episodes if e["policy"] == "ppo" and e["scenario"] == "hold"}
    assert ppo_seeds == {"100000", "100001", "100002"}
    assert "| zero | fell | 1 |" in (out / "results.md").read_text()
    assert doc["warnings"] == []


def validate_against_the_schema(doc):
    import jsonschema

    schema_path = Path(__file__).parents[3] / "experiments" / "report" / "results.schema.json"
    schema = json.loads(schema_path.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(doc, schema, cls=jsonschema.Draft202012Validator)
    # The schema does constrain: a result without its version is rejected.
    broken = {k: v for k, v in doc.items() if k != "schema_version"}
    with pytest.raises(jsonschema.ValidationError, match="schema_version"):
        jsonschema.validate(broken, schema, cls=jsonschema.Draft202012Validator)
    # ... and so is a version 2 document, and a leaderboard entry without its navigated rate.
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(
            {**doc, "schema_version": 2}, schema, cls=jsonschema.Draft202012Validator
        )
    if doc["leaderboard"]["entries"]:
        entry = {k: v for k, v in doc["leaderboard"]["entries"][0].items() if k != "navigated_rate"}
        old = {**doc, "leaderboard": {**doc["leaderboard"], "entries": [entry]}}
        with pytest.raises(jsonschema.ValidationError, match="navigated_rate"):
            jsonschema.validate(old, schema, cls=jsonschema.Draft202012Validator)


SCENARIO_FILE = """\
- name: heavy-tip
  description: the operator task with a 30 % heavier weight and 1 mrad encoder noise
  env_id: FurutaNav-v0
  options:
    commands: operator
    params: {m_w: 0.0234}
    angle_noise_std: 0.001
  episodes: 2
  seed: 5000
- name: fast-hold
  env_id: FurutaHold-v0
  options: {params: paper_fit, init_tilt: 0.02}
  episodes: 2
  seed: 6000
"""


def test_a_scenario_file_evaluates(tmp_path, capsys):
    path = tmp_path / "mine.yaml"
    path.write_text(SCENARIO_FILE)
    out = tmp_path / "eval"
    argv = ["evaluate", "--policy", "hinf", "--policy", "zero", "--scenario-file", str(path)]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    doc = json.loads((out / "results.json").read_text())
    validate_against_the_schema(doc)
    assert list(doc["scenarios"]) == ["heavy-tip", "fast-hold"]
    heavy = doc["scenarios"]["heavy-tip"]
    assert heavy["options"]["params"]["m_w"] == pytest.approx(0.0234)
    assert heavy["options"]["params"]["L_r"] == pytest.approx(0.47)  # the rest is table2
    assert heavy["seed"] == 5000 and heavy["episodes_run"] == 2
    with open(out / "episodes.csv", newline="") as f:
        seeds = {e["seed"] for e in csv.DictReader(f) if e["scenario"] == "fast-hold"}
    assert seeds == {"6000", "6001"}
    assert "heavy-tip: the operator task" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "- {name: a, env_id: FurutaHold-v0, episodes: 2, seed: 1, speed: 3}",
            "unknown key 'speed'",
        ),
        ("- {name: a, env_id: FurutaHold-v0, episodes: 2}", "missing key 'seed'"),
        ("- {name: a, env_id: Cart-v1, episodes: 2, seed: 1}", "key 'env_id'"),
        ("- {name: a, env_id: FurutaHold-v0, episodes: 0, seed: 1}", "key 'episodes'"),
        ("- {name: a, env_id: FurutaHold-v0, episodes: 2, seed: 3000000000}", "key 'seed'"),
        ("- {name: hold, env_id: FurutaHold-v0, episodes: 2, seed: 1}", "key 'name'"),
        (
            "- {name: a, env_id: FurutaHold-v0, episodes: 2, seed: 1, options: {wind: 1}}",
            "key 'options'",
        ),
        (
            "- {name: a, env_id: FurutaHold-v0, episodes: 2, seed: 1, options: {params: {m_x: 1}}}",
            "key 'options.params'",
        ),
        ("- {name: a, env_id: FurutaHold-v0, episodes: 2, seed: 1}\n" * 2, "'a' twice"),
        ("name: [unclosed", "not valid YAML"),
    ],
)
def test_bad_scenario_files_exit_2_naming_the_key(text, message, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SystemExit) as exc:
        main(
            [
                "evaluate",
                "--policy",
                "hinf",
                "--scenario-file",
                str(path),
                "--out",
                str(tmp_path / "x"),
            ]
        )
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_list_shows_scenarios(capsys):
    assert main(["evaluate", "--list"]) == 0
    out = capsys.readouterr().out
    assert "montecarlo" in out and "delay@20ms" in out and "operator" in out


def _scenario_file(tmp_path, change: str) -> str:
    """A scenario file 'mine' (FurutaHold-v0, 2 episodes, seed 1 000 000), ``change`` applied:
    ``key: value`` replaces a top-level key, or ``option: value`` adds an env option."""
    import yaml

    entry = {"name": "mine", "env_id": "FurutaHold-v0", "episodes": 2, "seed": 1_000_000}
    key, value = (part.strip() for part in change.split(":", 1))
    if key in entry:
        entry[key] = yaml.safe_load(value)
    else:
        entry["options"] = {key: yaml.safe_load(value)}
    path = tmp_path / "mine.yml"
    path.write_text(yaml.safe_dump(entry))
    return str(path)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["evaluate", "--policy", "runs/does-not-exist"], "unknown policy 'runs/does-not-exist'"),
        (["evaluate", "--policy", "hinf", "--scenario", "windy"], "unknown scenario 'windy'"),
        (["evaluate", "--policy", "hinf", "--episodes", "0"], "--episodes must be at least 1"),
        (
            ["evaluate", "--policy", "hinf", "--scenario", "hold", "--episodes", "1000000000"],
            "--episodes: episodes must be at most 100000, got 1000000000",
        ),
        (
            [
                *["evaluate", "--policy", "hinf", "--scenario-file", "FILE:seed: 2147480000"],
                *["--episodes", "5000"],
            ],
            "--episodes 5000: scenario 'mine': seeds 2147480000..2147484999 leave the evaluation",
        ),
        (
            ["evaluate", "--policy", "hinf", "--scenario-file", "FILE:episodes: 1000000000"],
            "key 'episodes' must be at most 100000, got 1000000000",
        ),
        (
            ["evaluate", "--policy", "hinf", "--scenario-file", "FILE:sim_dt: 1.0e-9"],
            "at most 1000 (sim_dt >= 1e-05 s",
        ),
        (["evaluate"], "at least one --policy"),
        (["evaluate", "--policy", "hinf", "--policy", "hinf"], "two policies are labelled"),
    ],
)
def test_bad_arguments_exit_2(argv, message, capsys, tmp_path):
    argv = [_scenario_file(tmp_path, a[5:]) if a.startswith("FILE:") else a for a in argv]
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_directory_that_is_not_a_run_exits_2(tmp_path, capsys):
    bogus = tmp_path / "not-a-run"
    bogus.mkdir()
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--policy", str(bogus), "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert "metadata.json" in capsys.readouterr().err
    assert Path(bogus).exists()


def test_agents_evaluated_off_their_training_setup_are_flagged(tmp_path, tiny_runs, capsys):
    import shutil

    run = tmp_path / "ppo-limit"
    shutil.copytree(tiny_runs[0], run)
    meta = json.loads((run / "metadata.json").read_text())
    meta["control"]["torque_limit"] = 0.3
    (run / "metadata.json").write_text(json.dumps(meta))
    out = tmp_path / "eval"
    argv = ["evaluate", "--policy", str(run), "--scenario", "hold", "--episodes", "1"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    assert "warning:" in capsys.readouterr().err
    warnings = json.loads((out / "results.json").read_text())["warnings"]
    assert warnings == [f"{run} on hold: torque limit 0.3 N·m, evaluated at 0.2"]


def test_a_result_set_is_one_generation(tmp_path, capsys):
    from experiments.protocol.aggregate import check_result_set

    out = tmp_path / "eval"
    argv = ["evaluate", "--policy", "zero", "--scenario", "hold", "--episodes", "2"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / f".results.csv.furuta-{dead.pid}-0123456789ab.tmp").write_text("a killed writer's")
    # The reproduction: a user's files below --out, and one beside ours, survive.
    (out / "p" / "s").mkdir(parents=True)
    (out / "p" / "s" / ".draft.tmp").write_text("user")
    (out / ".build.tmp").mkdir()
    (out / ".notes.abc.tmp").write_text("user")
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    assert sorted(p.name for p in out.glob(".*.tmp")) == [".build.tmp", ".notes.abc.tmp"]
    assert (out / "p" / "s" / ".draft.tmp").read_text() == "user"
    assert not (out / ".lock").exists()
    doc = check_result_set(out)
    assert set(doc["sha256"]) == {"results.csv", "episodes.csv", "results.md"}
    # A side file of another write (as an interrupted save would leave) is found out.
    (out / "episodes.csv").write_text((out / "episodes.csv").read_text() + "\n")
    with pytest.raises(ValueError, match="mixes two writes"):
        check_result_set(out)


def test_a_policy_of_another_task_is_skipped_or_refused(tmp_path, capsys):
    out = tmp_path / "eval"
    argv = ["evaluate", "--policy", "hinf", "--policy", "swingup", "--scenario", "hold"]
    argv += ["--scenario", "swingup", "--episodes", "2", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "hinf (a holding policy) does not play swingup" in captured.err
    assert "swingup (a swing-up policy) does not play hold" in captured.err
    doc = json.loads((out / "results.json").read_text())
    played = {(r["policy"], r["scenario"]) for r in doc["summary"]}
    assert played == {("hinf", "hold"), ("swingup", "swingup")}
    assert [e["policy"] for e in doc["leaderboard"]["entries"]] == ["hinf"]
    assert [e["policy"] for e in doc["swingup_leaderboard"]["entries"]] == ["swingup"]
    with pytest.raises(SystemExit) as exit_:
        main(["evaluate", "--policy", "hinf", "--scenario", "swingup", "--out", str(out)])
    assert exit_.value.code == 2
    assert "none of the scenarios is of its task" in capsys.readouterr().err


def test_a_full_disk_mid_set_leaves_the_previous_set_whole(tmp_path, capsys, monkeypatch):
    import errno

    import furuta_gym.runinfo
    from experiments.protocol.aggregate import check_result_set

    out = tmp_path / "o"
    argv = ["evaluate", "--scenario", "hold", "--episodes", "2", "--out", str(out), "--no-progress"]
    assert main(["evaluate", "--policy", "hinf", *argv[1:]]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    real_fsync = furuta_gym.runinfo.os.fsync
    calls = []

    def full(fd):  # the disk fills up at the second file of the set
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(furuta_gym.runinfo.os, "fsync", full)
    assert main(["evaluate", "--policy", "lqr", *argv[1:]]) == 1
    err = capsys.readouterr().err
    assert "No space left on device" in err and "as it was before or complete" in err
    assert len(err.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    doc = check_result_set(out)  # consistent, and all hinf
    assert list(doc["policies"]) == ["hinf"]


@pytest.mark.parametrize("kind", ["fifo", "symlink"])
def test_a_result_file_that_is_a_fifo_or_symlink_is_refused(tmp_path, capsys, kind):
    import os

    out = tmp_path / "o"
    out.mkdir()
    elsewhere = tmp_path / "elsewhere.csv"
    elsewhere.write_text("user")
    if kind == "fifo":
        os.mkfifo(out / "results.csv")
    else:
        (out / "results.csv").symlink_to(elsewhere)
    argv = ["evaluate", "--policy", "zero", "--scenario", "hold", "--episodes", "1"]
    with pytest.raises(SystemExit) as code:
        main([*argv, "--out", str(out), "--no-progress"])
    assert code.value.code == 2
    err = capsys.readouterr().err
    assert f"{out / 'results.csv'} exists and is a" in err and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == ["results.csv"]
    assert elsewhere.read_text() == "user"
