import json
import math

import pytest

from experiments.cli import main


def test_design_minimizes_and_certifies(capsys):
    assert main(["design"]) == 0
    out = capsys.readouterr().out
    assert "K = [0.12" in out and "γ certified  = 4.16" in out
    assert "paper's K (15) on this model: ‖T_zω‖∞ = 2.90" in out


def test_design_writes_json(tmp_path):
    path = tmp_path / "gain.json"
    assert main(["design", "--params", "table2", "--gamma", "4.9139", "--out", str(path)]) == 0
    data = json.loads(path.read_text())
    assert data["gamma"] == pytest.approx(4.9139) and data["hinf_norm"] <= 4.9139
    assert len(data["K"][0]) == 3 and data["provenance"]["versions"]["cvxpy"]


def test_design_brl_backs_off_by_default(capsys):
    assert main(["design", "--lmi", "brl"]) == 0
    out = capsys.readouterr().out
    assert "γ minimized  = 1.14112 (the exact infimum, by Riccati bisection" in out
    assert "central gain at γ = 1.16394 (unique; no LMI solve)" in out  # 1.02 γ_min
    assert "K = [5.1422, 58.7334, 9.7731]" in out and "‖T_zω‖∞      = 1.16372" in out


def test_design_dstab_designs_hinf_pole_and_certifies_it_in_the_loop(capsys):
    assert main(["design", "--lmi", "dstab"]) == 0
    out = capsys.readouterr().out
    assert "K = [0.0400, 0.907" in out and "γ certified  = 2.535" in out  # 0.1 % above γ_min
    assert "stable True" in out and "delay margin 5 steps" in out
    with pytest.raises(SystemExit) as exc:
        main(["design", "--lmi", "dstab", "--params", "table2"])
    assert exc.value.code == 2


def test_hinf_pole_backoff_is_checked():
    from baselines.hinf_pole import synthesize_pole

    for bad in (-1.0, math.nan):
        with pytest.raises(ValueError, match="backoff"):
            synthesize_pole(backoff=bad)


def test_infeasible_gamma_exits_1_naming_the_status(capsys):
    assert main(["design", "--gamma", "0.5"]) == 1
    assert "'infeasible'" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["design", "--gamma", "-1"],
        ["design", "--gamma", "nan"],
        ["design", "--params", "table3"],
        ["design", "--lmi", "riccati"],
        ["design", "--gamma", "5", "--backoff", "0.1"],
        ["design", "--gamma", "abc"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_params_have_one_spelling_and_the_other_is_accepted_with_a_note(capsys):
    assert main(["design", "--params", "paper_fit"]) == 0
    right = capsys.readouterr()
    assert "design model: paper_fit" in right.out and right.err == ""
    assert "γ certified  = 4.168" in right.out  # FurutaParams.paper_fit()'s linear model
    assert main(["design", "--params", "paper-fit"]) == 0
    other = capsys.readouterr()
    assert "'paper-fit' is spelled 'paper_fit'" in other.err
    assert other.out.replace("solve time", "")[:400] == right.out.replace("solve time", "")[:400]


def _delay_result(vertex, radius):
    import numpy as np

    from baselines.hinf_delay import DelayResult
    from baselines.loop import DiscreteController

    return DelayResult(
        controller=DiscreteController.static([[0.0, 1.0, 0.0, 0.0]], 0.01, "x"),
        gamma=1.135,
        hinf_norm=1.04,
        K=np.array([[0.1, 2.0, 0.3]]),
        nominal=2,
        vertex_gamma=vertex,
        vertex_radius=radius,
        feasible_delays=[d for d, g in vertex.items() if g is not None],
        gamma_min=0.75636,
        status="riccati",
        solve_time=1.0,
    )


def test_delay_lines_say_what_is_certified_and_agree_with_each_other():
    """Issue 21: no "LMI certified False" per delay followed by "certified delays [0, 1, 2]"."""
    from experiments.cli.design import delay_lines

    lines = delay_lines(_delay_result({0: 1.6, 1: None, 2: 1.5}, {0: 0.99, 1: 1.02, 2: 0.98}))
    text = "\n".join(lines)
    assert "γ_min = 0.75636 (bisection), γ = 1.13500; K = [0.1000, 2.0000, 0.3000]" in text
    assert "γ certified  = 1.13500 for the gain; ‖T_zω‖∞ = 1.04000 (state feedback" in text
    assert "  delay 0: spectral radius 0.99000, stable, ‖T_zω‖∞ = 1.6000" in lines
    assert "  delay 1: spectral radius 1.02000, unstable" in lines
    assert lines[-1] == "stable with a finite ‖T_zω‖∞ at delays: [0, 2]"
    assert "LMI" not in text


def test_design_delay_prints_one_consistent_certificate(capsys):
    assert main(["design", "--lmi", "delay"]) == 0
    out = capsys.readouterr().out
    assert "γ = 1.13500; K = [0.1045, 2.0572, 0.3455]" in out and "no solver" in out
    stable = [
        int(line.split()[1].rstrip(":"))
        for line in out.splitlines()
        if line.startswith("  delay ") and ", stable," in line
    ]
    assert stable == [0, 1, 2, 3, 4]
    assert "stable with a finite ‖T_zω‖∞ at delays: [0, 1, 2, 3, 4]" in out
    assert "stable True" in out and "delay margin 6 steps" in out
