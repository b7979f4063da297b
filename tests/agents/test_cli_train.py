"""`furuta train` from the command line: a run, Ctrl-C and --resume, and usage errors (exit 2)."""

from __future__ import annotations

import json
import os
import signal

import pytest

from agents.vec_env import FurutaSB3VecEnv
from experiments.cli import main

TINY = [
    "--n-envs", "2",
    "--override", "n_steps=32", "batch_size=32", "n_epochs=2",
    "--no-progress-bar", "--no-tensorboard", "--eval-freq", "128", "--eval-episodes", "3",
]  # fmt: skip


def test_train_then_rollout_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--algo", "ppo", "--timesteps", "256", "--out", str(out), *TINY]) == 0
    printed = capsys.readouterr().out
    assert "for 256 steps" in printed and str(out) in printed and "falls" in printed
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["algorithm"] == "ppo" and meta["hyperparams"]["n_steps"] == 32
    # The run is a policy for the rest of the CLI.
    assert main(["rollout", "--env", "FurutaHold-v0", "--policy", str(out), "--steps", "20"]) == 0
    assert "rms_theta2" in capsys.readouterr().out


def test_ctrl_c_saves_a_checkpoint_and_resume_continues(tmp_path, capsys, monkeypatch):
    """A real SIGINT in the middle of training, as Ctrl-C sends it."""
    calls = {"n": 0}
    step_wait = FurutaSB3VecEnv.step_wait

    def step_wait_then_ctrl_c(self):
        calls["n"] += self.num_envs == 2  # the training envs, not the evaluation's 3
        if calls["n"] == 100 and self.num_envs == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return step_wait(self)

    monkeypatch.setattr(FurutaSB3VecEnv, "step_wait", step_wait_then_ctrl_c)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    out = tmp_path / "run"
    try:
        rc = main(["train", "--algo", "ppo", "--timesteps", "512", "--out", str(out), *TINY])
    finally:
        signal.signal(signal.SIGINT, previous)
    assert rc == 130
    printed = capsys.readouterr().out
    assert "interrupted after" in printed and f"furuta train --resume {out}" in printed
    meta = json.loads((out / "metadata.json").read_text())
    # 99 steps of 2 were taken, but only three whole rollouts of 2 x 32 were trained on: the
    # fourth, cut short, is not counted (the resume collects it again)
    assert meta["status"] == "interrupted" and meta["timesteps_done"] == 192
    assert (out / "checkpoints" / str(meta["timesteps_done"]) / "model.zip").is_file()

    monkeypatch.setattr(FurutaSB3VecEnv, "step_wait", step_wait)
    assert main(["train", "--resume", str(out), "--no-progress-bar"]) == 0
    meta = json.loads((out / "metadata.json").read_text())
    # PPO trains whole rollouts (of 64 steps from the checkpoint at 192): it ends at 512.
    assert meta["status"] == "complete" and meta["timesteps_done"] == 512
    # Evaluations every 128 steps, across the interrupt (the last one is of the final model).
    evaluations = json.loads((out / "evaluations.json").read_text())
    assert [e["timesteps"] for e in evaluations] == [128, 256, 384, 512]


def _hp(tmp_path, text: str, name: str = "hp.yml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


GOOD = "FurutaHold-v0:\n  n_timesteps: 1000\n  policy: MlpPolicy\n"
HP = ["--algo", "ppo", "--hyperparams"]


def bad(text: str) -> list[str]:
    """--hyperparams with a file holding ``text`` (written by the test)."""
    return [*HP, "FILE:" + text]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--algo", "dqn"], "invalid choice: 'dqn'"),
        (["--algo", "ppo", "--env", "CartPole-v1"], "invalid choice: 'CartPole-v1'"),
        (["--algo", "ppo", "--timesteps", "0"], "--timesteps: must be positive, got 0"),
        (["--algo", "ppo", "--timesteps", "-5"], "--timesteps: must be positive"),
        (["--algo", "ppo", "--timesteps", "1.5"], "--timesteps: expected an integer"),
        (["--algo", "ppo", "--n-envs", "0"], "--n-envs: must be positive"),
        (["--algo", "ppo", "--residual", "pid"], "invalid choice: 'pid'"),
        (["--algo", "ppo", "--env-kwargs", "speed"], "--env-kwargs expects key=value"),
        (["--algo", "ppo", "--env-kwargs", "speed=1"], "bad env options"),
        ([], "--algo is required"),
        (["--resume", "{tmp}/nowhere"], "no such run directory"),
        ([*HP, "{tmp}/missing.yml"], "cannot read hyperparameter file"),
        ([*HP, "{tmp}"], "cannot read hyperparameter file"),
        (bad("a: b: c"), "not valid YAML"),
        (bad("- 1\n- 2\n"), "expected a mapping"),
        (bad("Other-v0: {}\n"), "no entry for FurutaHold-v0"),
        (bad("FurutaHold-v0: 3\n"), "must be a mapping"),
        (bad("FurutaHold-v0: {policy: MlpPolicy}"), "n_timesteps is missing"),
        (bad("FurutaHold-v0: {n_timesteps: -3}"), "n_timesteps must be a positive integer"),
        (bad(GOOD.replace("MlpPolicy", "CnnPolicyX")), "unknown policy 'CnnPolicyX'"),
        (bad(GOOD + "  learning_rate: fast\n"), "not a schedule"),
        (bad(GOOD + "  learning_rate: 3e-4\n"), "write !!float 3e-4"),
        (bad(GOOD + "  n_step: 8\n"), "unknown hyperparameter(s) ['n_step']"),
        (bad(GOOD + "  policy_kwargs: \"__import__('os')\"\n"), "only dict(key=value, ...)"),
        (bad(GOOD + '  policy_kwargs: "dict(f=os.system)"\n'), "unknown name 'os'"),
        (bad(GOOD + '  normalize: "dict(norm_ob=True)"\n'), "unknown normalize option"),
        (bad(GOOD + "  env_wrapper: x.Y\n"), "'env_wrapper' is not supported"),
        (bad(GOOD + "  noise_type: normal\n  noise_std: 0.1\n"), "action noise applies to"),
        # Overrides are checked before training starts (no half-written run).
        (["--algo", "ppo", "--override", "n_epochs=abc"], "n_epochs must be an integer, got 'abc'"),
        (["--algo", "ppo", "--override", "n_steps=2.5"], "n_steps must be an integer, got 2.5"),
        (["--algo", "sac", "--override", "tau=fast"], "tau must be a number, got 'fast'"),
        (["--algo", "ppo", "--override", "use_sde=1"], "use_sde must be true or false, got 1"),
        # Options whose cost has no bound are refused, naming the bound.
        (
            [
                *["--algo", "ppo", "--env", "FurutaNav-v0"],
                *["--env-kwargs", "commands=telegraph", "command_options={'horizon': 1e15}"],
            ],
            "TelegraphConfig.horizon must be at most 3600 s",
        ),
        (["--algo", "ppo", "--env-kwargs", "sim_dt=1e-9"], "at most 1000 (sim_dt >= 1e-05 s"),
        (
            ["--algo", "ppo", "--n-envs", "65536", "--timesteps", "2048"],
            "one rollout of ppo (n_steps × n_envs = 256 × 65536 = 16777216 env steps) is more "
            "than 100× the budget of 2048 steps",
        ),
        (
            ["--algo", "sac", "--n-envs", "65536", "--timesteps", "512"],
            "one step of each of the 65536 envs = 65536 env steps) is more than 100× the budget",
        ),
    ],
)
def test_usage_errors_exit_2_with_a_clear_message(argv, message, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    argv = [_hp(tmp_path, a[5:]) if a.startswith("FILE:") else a for a in argv]
    with pytest.raises(SystemExit) as exc:
        main(["train", *argv, "--out", str(tmp_path / "out"), "--no-progress-bar"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_a_finished_run_is_not_overwritten_without_asking(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--algo", "a2c", "--timesteps", "64", "--out", str(out), *TINY[:2]]
    argv += ["--override", "n_steps=8", "--no-progress-bar", "--no-tensorboard"]
    argv += ["--eval-freq", "0", "--checkpoint-freq", "0"]
    assert main(argv) == 0
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2 and "already holds a run" in capsys.readouterr().err
    assert main([*argv, "--overwrite"]) == 0


def test_sigterm_saves_a_checkpoint_like_ctrl_c(tmp_path, capsys, monkeypatch):
    """SIGTERM (timeout, Slurm, docker stop) checkpoints, and exits 143."""
    calls = {"n": 0}
    step_wait = FurutaSB3VecEnv.step_wait

    def step_wait_then_sigterm(self):
        calls["n"] += self.num_envs == 2
        if calls["n"] == 40 and self.num_envs == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        return step_wait(self)

    monkeypatch.setattr(FurutaSB3VecEnv, "step_wait", step_wait_then_sigterm)
    out = tmp_path / "run"
    before = signal.getsignal(signal.SIGTERM)
    rc = main(["train", "--algo", "ppo", "--timesteps", "512", "--out", str(out), *TINY])
    assert rc == 143
    assert signal.getsignal(signal.SIGTERM) == before  # the handler is restored
    assert f"furuta train --resume {out}" in capsys.readouterr().out
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "interrupted" and meta["timesteps_done"] == 64  # one whole rollout
    assert (out / "checkpoints" / "64" / "policy.json").is_file()


def test_a_diverging_training_stops_with_one_message(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--algo", "ppo", "--timesteps", "512", "--out", str(out), *TINY]
    argv.insert(argv.index("n_epochs=2") + 1, "learning_rate=1000")
    rc = main([*argv, "--checkpoint-freq", "64"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "training diverged" in err and "Traceback" not in err and len(err.splitlines()) == 1
    assert not (out / "metadata.json").exists()  # nothing of the diverged network is saved


def test_a_second_writer_exits_2_naming_the_holder(tmp_path, capsys):
    import socket
    import subprocess

    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen(["sleep", "30"])
    try:
        lock = {"pid": holder.pid, "host": socket.gethostname(), "since": "now"}
        (out / ".lock").write_text(json.dumps(lock))
        argv = ["train", "--algo", "ppo", "--timesteps", "64", "--out", str(out), *TINY]
        with pytest.raises(SystemExit) as code:
            main(argv)
        assert code.value.code == 2
        err = capsys.readouterr().err
        assert f"is in use: a furuta train run held by pid {holder.pid}" in err
        # a reader is told that it is training
        with pytest.raises(SystemExit):
            main(["rollout", "--env", "FurutaHold-v0", "--policy", str(out), "--steps", "5"])
        assert f"is still training (pid {holder.pid}" in capsys.readouterr().err
    finally:
        holder.kill()
        holder.wait()
    # The holder is gone: the lock is stale, the run goes ahead, and cleans a killed
    # writer's temporary files.
    orphan = out / f".model.zip.furuta-{holder.pid}-0123456789ab.tmp"
    orphan.write_bytes(b"half")
    (out / ".user.tmp").write_bytes(b"not ours")
    argv = ["train", "--algo", "ppo", "--timesteps", "64", "--out", str(out), *TINY]
    assert main([*argv, "--checkpoint-freq", "0"]) == 0
    assert not (out / ".lock").exists() and not orphan.exists()
    assert [p.name for p in out.rglob("*.tmp")] == [".user.tmp"]
    capsys.readouterr()
    # Killed before its final save: readers name the last checkpoint, not "not a run".
    (out / "metadata.json").unlink()
    with pytest.raises(SystemExit) as code:
        main(["rollout", "--env", "FurutaHold-v0", "--policy", str(out), "--steps", "5"])
    assert code.value.code == 2
    assert "run interrupted, last checkpoint at 64 steps" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["file", "unwritable"])
def test_an_out_that_cannot_be_a_run_directory_exits_2(bad, tmp_path, capsys):
    if bad == "file":
        out = tmp_path / "afile"
        out.write_text("x")
    else:
        if os.geteuid() == 0:
            out = tmp_path / "x"
            (tmp_path / "x").write_text("a file")
            out = out / "sub"  # a path under a file: not creatable, even as root
        else:
            locked = tmp_path / "ro"
            locked.mkdir(mode=0o500)
            out = locked / "run"
    argv = ["train", "--algo", "ppo", "--timesteps", "64", "--out", str(out), *TINY]
    with pytest.raises(SystemExit) as code:
        main(argv)
    assert code.value.code == 2
    err = capsys.readouterr().err
    assert "cannot write the run directory" in err and "Traceback" not in err


def test_the_residual_choices_are_the_residual_bases():
    # cli.train spells them out (its --help loads no SB3); they must stay agents.residual's.
    import argparse

    from agents.residual import RESIDUALS
    from experiments.cli import train as cli_train

    parser = argparse.ArgumentParser()
    cli_train.add_arguments(parser)
    (action,) = [a for a in parser._actions if a.dest == "residual"]
    assert tuple(action.choices) == tuple(RESIDUALS)
