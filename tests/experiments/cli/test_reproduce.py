import json

import numpy as np
import pytest

from experiments.cli import main
from experiments.cli.reproduce import press_displacements


def test_reproduce_checks_every_claim_and_passes(tmp_path, capsys):
    plot, out = tmp_path / "figs.png", tmp_path / "claims.json"
    assert main(["reproduce", "--plot", str(plot), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "all claims hold" in text and "[FAIL]" not in text
    assert text.count("[PASS]") == 10
    assert "γ = 4.1608" in text and "K = [0.1202, 2.4531, 0.4280]" in text
    doc = json.loads(out.read_text())
    claims = {c["name"]: c for c in doc["claims"]}
    assert doc["passed"] and claims["pendulum_under_1deg"]["value"] < 1.0
    assert claims["disk_over_25deg"]["value"] > 25.0
    assert claims["paper_K_norm"]["value"] == pytest.approx(2.9025, abs=1e-3)
    assert claims["w_rate_near_zero"]["value"] < 0.1
    assert doc["scenario"]["seed"] == 200_000 and doc["provenance"]["git_commit"] is not None
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_reproduce_exits_1_when_a_claim_fails(capsys):
    # Weaker magnets: the disk no longer moves 25° per press.
    assert main(["reproduce", "--env-kwargs", "mdc={'w0': 0.002}"]) == 1
    text = capsys.readouterr().out
    assert "[FAIL] smallest disk displacement" in text and "claim(s) failed" in text
    assert "[PASS] max |θ2|" in text


def test_press_displacements_counts_complete_presses_only():
    dt = 0.01
    command = np.array([0] * 10 + [1] * 20 + [0] * 150 + [-1] * 20 + [0] * 10 + [1] * 5, float)
    theta1 = np.cumsum(command) * 1.0  # one unit per pressed step, held between presses
    out = press_displacements(theta1, command, dt)
    # Right press from its first step (θ1 = 1) to 1 s after release (θ1 = 20); the left
    # press is read at the end (less than 1 s after it); the last press is still held at the
    # end and is left out.
    assert out == [(1.0, 19.0), (-1.0, float(theta1[-1] - theta1[180]))]
    assert theta1[-1] - theta1[180] == -19.0 + 5.0


def test_bad_env_kwargs_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--env-kwargs", "speed=3"])
    assert exc.value.code == 2
    assert "unknown Furuta env option" in capsys.readouterr().err
