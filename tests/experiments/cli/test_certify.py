"""furuta certify: a baseline and a run directory, JSON output, usage errors."""

from __future__ import annotations

import json
import shutil

import pytest

from agents import TrainConfig, train
from experiments.cli import main

KEYS = {
    "stable",
    "spectral_radius",
    "poles",
    "hinf_norm",
    "gain_margin_db",
    "phase_margin_deg",
    "disk_margin",
    "delay_margin_steps",
    "delay_margin_s",
    "equilibrium_torque",
}


def _json(argv, capsys) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_hinf_json(capsys) -> None:
    out = _json(["certify", "--policy", "hinf", "--json"], capsys)
    assert KEYS <= set(out)
    assert out["stable"] is True and out["delay_margin_steps"] == 1
    assert out["equilibrium_torque"] == 0.0
    assert all(len(p) == 2 for p in out["poles"])
    assert "provenance" in out
    delayed = _json(
        ["certify", "--policy", "hinf", "--json", "--env-kwargs", "measurement_delay=1"], capsys
    )
    assert delayed["stable"] is False and delayed["hinf_norm"] is None


def test_text_and_roa(tmp_path, capsys) -> None:
    plot = tmp_path / "roa.png"
    assert main(["certify", "--policy", "lqr", "--roa", "2", "--roa-plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "STABLE" in out and "region of attraction" in out
    assert plot.stat().st_size > 1000


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    config = TrainConfig(
        algo="ppo",
        env_id="FurutaHold-v0",
        timesteps=128,
        n_envs=2,
        overrides={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
        seed=0,
        out=tmp_path_factory.mktemp("certify") / "run",
        progress_bar=False,
        eval_freq=0,
        checkpoint_freq=0,
        tensorboard=False,
    )
    return train(config)


def test_run_directory(run_dir, capsys) -> None:
    out = _json(["certify", "--policy", str(run_dir), "--json"], capsys)
    assert KEYS <= set(out)
    assert isinstance(out["stable"], bool)
    assert any("linearized" in note for note in out["notes"])


def test_unknown_layout_is_refused(run_dir, tmp_path, capsys) -> None:
    copy = shutil.copytree(run_dir, tmp_path / "copy")
    meta = json.loads((copy / "metadata.json").read_text())
    meta["env_kwargs"] = {**meta["env_kwargs"], "history": 3}
    (copy / "metadata.json").write_text(json.dumps(meta))
    assert main(["certify", "--policy", str(copy)]) == 1
    assert "history" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["certify", "--policy", "nonsense"],
        ["certify", "--policy", "hinf", "--roa", "1"],
        ["certify", "--policy", "hinf", "--roa", "400"],
        ["certify", "--policy", "hinf", "--roa", "100000"],
        ["certify", "--policy", "hinf", "--roa-plot", "x.png"],
        ["certify", "--policy", "hinf", "--env-kwargs", "bogus=1"],
    ],
)
def test_usage_errors(argv, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


@pytest.mark.parametrize("kind", ["fifo", "symlink"])
def test_a_roa_plot_that_is_a_fifo_or_symlink_is_refused_before_the_work(tmp_path, capsys, kind):
    import os
    import stat

    from executor_case import special_output  # tests/experiments

    plot, real = special_output(tmp_path, "roa.png", kind)
    with pytest.raises(SystemExit) as code:
        main(["certify", "--policy", "lqr", "--roa", "2", "--roa-plot", str(plot)])
    assert code.value.code == 2
    captured = capsys.readouterr()
    assert f"--roa-plot {plot} exists and is a" in captured.err
    assert captured.out == ""  # refused before the certificate's work
    mode = os.lstat(plot).st_mode
    assert stat.S_ISFIFO(mode) if kind == "fifo" else stat.S_ISLNK(mode)
    assert real.read_bytes() == b"user"


@pytest.mark.parametrize("n", ["400", "100000"])
def test_a_roa_grid_past_the_limit_is_one_line_naming_it(n, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["certify", "--policy", "hinf", "--roa", n])
    assert exc.value.code == 2
    captured = capsys.readouterr()
    assert f"--roa must be 0 (skip) or a grid size from 2 to 201, got {n}" in captured.err
    assert len(captured.err.strip().splitlines()) == 1 and captured.out == ""


def test_region_of_attraction_refuses_a_grid_past_the_limit() -> None:
    from experiments.certify.roa import MAX_ROA_GRID, region_of_attraction

    with pytest.raises(ValueError, match="n must be at most 201"):
        region_of_attraction(lambda env: None, n=MAX_ROA_GRID + 1)


def test_certify_reports_lqg_track_s_command_loop(capsys) -> None:
    """lqg-track's certificate reports its command path (issue 23)."""
    from baselines.loop import command_response
    from baselines.lqg_track import LQGTrackController
    from experiments.run.policies import list_policies
    from furuta_gym.config import FurutaConfig

    out = _json(["certify", "--policy", "lqg-track", "--json"], capsys)
    assert out["stable"] and out["delay_margin_steps"] >= 5
    expected = command_response(FurutaConfig(), LQGTrackController().command_path()).dc_gain
    assert out["command_response"]["dc_gain"] == pytest.approx(expected, rel=1e-9)
    assert main(["certify", "--policy", "lqg-track"]) == 0
    assert "command → θ̇1" in capsys.readouterr().out
    assert _json(["certify", "--policy", "lqg", "--json"], capsys)["command_response"] is None
    assert "lqg-track" in list_policies()
