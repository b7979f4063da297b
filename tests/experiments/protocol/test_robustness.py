import math

import pytest

from experiments.protocol.robustness import LEVEL_PASSED, robustness_scores
from experiments.protocol.scenarios import FAMILIES
from experiments.report.plots import plot_breaking_points


def rows_for(policy, family, rates, metric="navigated"):
    return [
        {"policy": policy, "scenario": s.name, "metric": metric, "mean": r}
        for s, r in zip(family.levels, rates, strict=True)
    ]


def test_scores_are_the_fraction_of_levels_held_and_the_range_around_nominal():
    delay = FAMILIES["delay"]  # 0, 10, 20, 30, 40 ms; nominal 0 ms
    mw = FAMILIES["m_w"]  # -50 % .. +150 %, nominal at index 5
    rows = rows_for("a", delay, [1.0, 1.0, 0.95, 0.5, 1.0])  # breaks at 30 ms
    rows += rows_for("a", mw, [0.0] * 3 + [1.0] * 10 + [0.2] * 8)
    rows += rows_for("b", delay, [0.0] * 5) + rows_for("b", mw, [LEVEL_PASSED - 0.01] * 21)
    scores = robustness_scores(rows, [delay, mw], ["a", "b"])
    a = scores["a"]["families"]
    assert a["delay"]["score"] == pytest.approx(4 / 5)
    assert a["delay"]["passed_range"] == (0.0, 20.0)  # 40 ms passes again, beyond the break
    assert a["m_w"]["score"] == pytest.approx(10 / 21)
    assert a["m_w"]["passed_range"] == (-20.0, 70.0)
    assert a["m_w"]["nominal"] == 0.0
    assert scores["a"]["overall"] == pytest.approx((4 / 5 + 10 / 21) / 2)
    b = scores["b"]
    assert b["overall"] == 0.0 and b["families"]["delay"]["passed_range"] is None


def test_breaking_point_figure(tmp_path):
    delay, mw = FAMILIES["delay"], FAMILIES["m_w"]
    rows = rows_for("hinf", delay, [1.0, 0.0, 0.0, 0.0, 0.0])
    rows += rows_for("lqr", delay, [1.0, 1.0, 0.4, 0.0, 0.0])
    rows += rows_for("lqr", mw, [math.nan] + [1.0] * 20)
    scores = robustness_scores(rows, [delay, mw], ["hinf", "lqr"])
    path = plot_breaking_points(scores, [delay, mw], tmp_path / "b.png")
    assert path.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="no family"):
        plot_breaking_points(scores, [FAMILIES["c2"]], tmp_path / "x.png")


def test_paired_robustness_curves(tmp_path):
    from experiments.report.plots import plot_robustness

    delay = FAMILIES["delay"]
    rows = rows_for("hinf", delay, [1.0, 0.0, 0.0, 0.0, 0.0])
    for r, d in zip(
        rows_for("lqr", delay, [1.0, 1.0, 0.4, 0.0, 0.0]), [0, 1, 0.4, 0, 0], strict=True
    ):
        r["paired"] = {"hinf": {"diff": d, "diff_low": d - 0.1, "diff_high": d + 0.1}}
        rows.append(r)
    path = plot_robustness(rows, [delay], "navigated", tmp_path / "p.png", paired="hinf")
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_a_level_passes_on_navigated_not_on_held():
    # protocol v3: on FurutaNav-v0 levels an upright policy whose disk runs away (held,
    # not navigated) does not pass; a holding-only scenario counts held.
    from experiments.protocol.robustness import success_metric
    from experiments.protocol.scenarios import get_scenario

    c1 = FAMILIES["c1"]
    n = len(c1.levels)
    rows = rows_for("upright", c1, [1.0] * n, metric="held")
    rows += rows_for("upright", c1, [1.0] * (n // 2) + [0.0] * (n - n // 2))
    scores = robustness_scores(rows, [c1], ["upright"])
    fam = scores["upright"]["families"]["c1"]
    assert fam["metric"] == "navigated"
    assert fam["score"] == pytest.approx((n // 2) / n) and n // 2 < n
    assert fam["success_rate"][-1] == 0.0 and not fam["passed"][-1]
    assert success_metric(get_scenario("operator")) == "navigated"
    assert success_metric(get_scenario("hold")) == "held"


def test_paired_curves_without_any_other_policy_still_draw(tmp_path):
    from experiments.report.plots import plot_robustness

    delay = FAMILIES["delay"]
    rows = rows_for("hinf", delay, [1.0, 0.0, 0.0, 0.0, 0.0])  # nothing to pair with
    path = plot_robustness(rows, [delay], "navigated", tmp_path / "p.png", paired="hinf")
    assert path.read_bytes()[:4] == b"\x89PNG"
