import pytest

from experiments.cli import main


def test_rollout_prints_the_episode_and_its_metrics(capsys, tmp_path):
    plot = tmp_path / "r.png"
    argv = ["rollout", "--policy", "hinf", "--steps", "300", "--env-kwargs", "commands=pulses"]
    assert main([*argv, "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "held for 3.0 s" in out and "rms_theta2" in out and "agreement" in out
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_rollout_zero_policy_falls(capsys):
    assert main(["rollout", "--policy", "zero", "--env", "FurutaHold-v0"]) == 0
    assert "fell" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["rollout", "--policy", "nonexistent"],
        ["rollout", "--env", "CartPole-v1"],
        ["rollout", "--steps", "0"],
        ["rollout", "--env-kwargs", "speed=2"],
        ["rollout", "--env-kwargs", "noequals"],
        ["rollout", "--env-kwargs", "torque_limit=-1"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_rollout_and_play_default_to_the_env_the_run_trained_on(tmp_path, capsys):
    from agents import TrainConfig, train

    run = train(
        TrainConfig(
            algo="ppo",
            env_id="FurutaHold-v0",
            timesteps=64,
            n_envs=2,
            overrides={"n_steps": 32, "batch_size": 32, "n_epochs": 1},
            out=tmp_path / "run",
            progress_bar=False,
            eval_freq=0,
            checkpoint_freq=0,
            tensorboard=False,
        )
    )
    assert main(["rollout", "--policy", str(run), "--steps", "20"]) == 0
    out = capsys.readouterr().out
    assert f"env FurutaHold-v0: the env {run} trained on" in out
    assert "FurutaHold-v0 with 'none' commands" in out
    assert main(["rollout", "--policy", str(run), "--steps", "20", "--env", "FurutaNav-v0"]) == 0
    assert "FurutaNav-v0 with 'operator' commands" in capsys.readouterr().out  # as asked
    assert main(["rollout", "--policy", "hinf", "--steps", "20"]) == 0
    assert "FurutaNav-v0 with" in capsys.readouterr().out  # a baseline: the default env
    argv = ["play", "--headless", "--duration", "0.2", "--policy", "hinf", "--policy", str(run)]
    assert main(argv) == 0
    assert "furuta play: FurutaHold-v0, policies 1 hinf" in capsys.readouterr().out


@pytest.mark.parametrize("kind", ["fifo", "symlink"])
def test_a_plot_path_that_is_a_fifo_or_symlink_is_refused_not_replaced(tmp_path, capsys, kind):
    import os

    from executor_case import special_output  # tests/experiments

    plot, real = special_output(tmp_path, "r.png", kind)
    argv = ["rollout", "--policy", "hinf", "--steps", "10", "--plot", str(plot)]
    with pytest.raises(SystemExit) as code:
        main(argv)
    assert code.value.code == 2
    err = capsys.readouterr().err
    assert f"--plot {plot} exists and is a" in err and len(err.strip().splitlines()) == 1
    assert os.path.islink(plot) if kind == "symlink" else not plot.is_file()
    assert real.read_bytes() == b"user"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.png", "real.png"]
