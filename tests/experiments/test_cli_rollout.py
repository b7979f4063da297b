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
