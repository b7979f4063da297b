import math

import numpy as np
import pytest

from experiments.protocol.stats import (
    LOWER_IS_WORSE,
    bootstrap_ci,
    bootstrap_means,
    cvar,
    paired,
    ratio,
    summarize,
    wilson_interval,
    worse_direction,
)
from furuta_gym.metrics import METRICS


def test_every_metric_has_a_direction():
    assert {worse_direction(m) for m in METRICS} == {"higher", "lower"}
    assert {m for m in METRICS if worse_direction(m) == "lower"} == set(LOWER_IS_WORSE)
    with pytest.raises(ValueError, match="unknown metric"):
        worse_direction("return")


def test_cvar_averages_the_worst_tenth_in_the_metrics_direction():
    values = np.arange(1.0, 21.0)  # 20 values: the worst 10 % are 2 of them
    assert cvar(values, "rms_theta2") == pytest.approx((19 + 20) / 2)
    assert cvar(values, "uptime") == pytest.approx((1 + 2) / 2)
    # ceil(0.1 * 5) = 1 value; NaNs are left out.
    assert cvar([3.0, math.nan, 1.0, 2.0, 5.0, 4.0], "max_theta2") == 5.0
    assert cvar([0.9, 0.5, 0.7], "agreement") == 0.5
    assert math.isnan(cvar([math.nan], "fell"))


def test_bootstrap_interval_is_seeded_and_brackets_the_mean():
    rng = np.random.default_rng(5)
    x = rng.normal(2.0, 1.0, size=200)
    low, high = bootstrap_ci([x])
    assert (low, high) == bootstrap_ci([x])  # fixed seed
    assert low < x.mean() < high
    # The bootstrap standard error of a mean is about sigma/sqrt(n): the 95 % width is ~3.92 of it.
    assert high - low == pytest.approx(3.92 * x.std() / math.sqrt(x.size), rel=0.15)
    assert bootstrap_ci([[1.0, 1.0, 1.0]]) == (1.0, 1.0)
    assert all(math.isnan(v) for v in bootstrap_ci([[math.nan]]))
    with pytest.raises(ValueError):
        bootstrap_ci([x], level=1.5)


def test_run_level_bootstrap_carries_the_seed_to_seed_variation():
    # Three seeds, constant within each but far apart (as sac's 22.5, 537, 54.5): resampling
    # episodes within seeds would collapse to the pooled mean; resampling seeds does not.
    groups = [[22.5] * 20, [537.0] * 20, [54.5] * 20]
    low, high = bootstrap_ci(groups)
    assert low == pytest.approx(22.5) and high == pytest.approx(537.0)
    dist = bootstrap_means(groups)
    assert dist.shape == (2000,) and np.all((dist >= 22.5 - 1e-9) & (dist <= 537 + 1e-9))
    # The episodes are shared by the seeds: one seed whose episodes differ from each other.
    wide = bootstrap_ci([[0.0, 1.0] * 10, [0.0, 1.0] * 10])
    assert wide[0] < 0.5 < wide[1]
    with pytest.raises(ValueError, match="same episodes"):
        bootstrap_ci([[0.0] * 10, [1.0] * 30])


def test_rates_get_a_binomial_interval_never_zero_width():
    from scipy import stats

    low, high = wilson_interval(0, 50)
    assert low == 0.0 and high == pytest.approx(0.0713, abs=5e-4)
    ref = stats.binomtest(7, 40).proportion_ci(0.95, method="wilson")
    assert wilson_interval(7, 40) == pytest.approx((ref.low, ref.high))
    out = summarize([np.zeros(50)], "fell")
    assert out["mean"] == 0.0 and out["ci_method"] == "wilson"
    assert (out["ci_low"], out["ci_high"]) == pytest.approx((0.0, 0.0713), abs=5e-4)
    # A learned policy: the union with the run-level interval (seeds at 0.12, 1 and 1).
    seeds = [np.r_[np.ones(6), np.zeros(44)], np.ones(50), np.ones(50)]
    agent = summarize(seeds, "fell")
    assert agent["ci_method"] == "wilson+bootstrap"
    # v1 gave 0.71 [0.68, 0.74] for such seeds; the seed draw widens it to about [0.14, 1].
    assert agent["ci_low"] < 0.2 and agent["ci_high"] == 1.0
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_summarize_pools_seeds_and_reports_clipped_seed_means():
    out = summarize([[1.0, 2.0, 3.0], [2.0, 3.0, math.nan], [4.0, 5.0, 6.0]], "rms_theta2")
    assert out["n"] == 9 and out["n_valid"] == 8
    assert out["mean"] == pytest.approx(26.0 / 8)
    assert out["seed_means"] == pytest.approx([2.0, 2.5, 5.0])
    m, s = np.mean([2.0, 2.5, 5.0]), np.std([2.0, 2.5, 5.0], ddof=1)
    half = 4.302652729911275 * s / math.sqrt(3)  # t_{0.975, 2}
    assert out["seed_ci_low"] == pytest.approx(max(0.0, m - half))
    assert out["seed_ci_high"] == pytest.approx(m + half)
    assert out["cvar10"] == 6.0 and out["worse"] == "higher"
    # t-intervals are clipped to the metric's range: fell [-0.93, 1.54] becomes [0, 1].
    fell = summarize([[0.0] * 4, [1.0] * 4, [1.0] * 4], "fell")
    assert fell["seed_ci_low"] == 0.0 and fell["seed_ci_high"] == 1.0
    single = summarize([[0.5, 0.7]], "agreement")
    assert "seed_means" not in single and single["cvar10"] == 0.5
    empty = summarize([[math.nan, math.nan]], "agreement")
    assert empty["n_valid"] == 0 and math.isnan(empty["mean"])


def test_paired_differences_ratios_and_sign_test():
    rng = np.random.default_rng(1)
    base = rng.uniform(1.0, 2.0, 30)
    out = paired([base - 0.5], [base], "rms_theta2")
    assert out["diff"] == pytest.approx(-0.5)
    assert out["diff_low"] == pytest.approx(-0.5) and out["diff_high"] == pytest.approx(-0.5)
    assert (out["wins"], out["ties"], out["losses"]) == (30, 0, 0)
    assert out["p_value"] < 1e-8 and out["better"] == "lower"
    r = (base - 0.5).mean() / base.mean()
    assert out["ratio"] == pytest.approx(r)
    assert out["ratio_low"] <= r <= out["ratio_high"] < 1.0
    # Higher is better for agreement: a larger value wins.
    agree = paired([np.full(10, 0.9)], [np.full(10, 0.8)], "agreement")
    assert agree["wins"] == 10 and agree["better"] == "higher" and agree["diff"] > 0
    # Equal values tie; the sign test has nothing to reject.
    same = paired([base], [base], "rms_theta2")
    assert same["ties"] == 30 and same["p_value"] == 1.0 and same["diff"] == 0.0
    # Survivor-only metrics: only the pairs where both survived count; none, no ratio.
    policy = base.copy()
    policy[:10] = math.nan
    part = paired([policy], [base], "rms_tracking")
    assert part["n_pairs"] == 20
    nothing = paired([np.full(30, math.nan)], [base], "rms_tracking")
    assert nothing["n_pairs"] == 0 and nothing["ratio"] is None and nothing["diff"] is None
    # Several seeds against one baseline: pairs pooled over seeds, seed variation in the CI.
    seeds = paired([base - 1.0, base + 1.0, base], [base], "rms_theta2")
    assert seeds["n_pairs"] == 90 and seeds["diff"] == pytest.approx(0.0)
    assert seeds["diff_low"] < -0.3 and seeds["diff_high"] > 0.3
    with pytest.raises(ValueError, match="same episodes"):
        paired([base], [base[:5]], "rms_theta2")


def test_ratio_is_undefined_against_zero_or_nan():
    assert ratio(2.0, 4.0) == 0.5
    assert ratio(1.0, 0.0) is None
    assert ratio(math.nan, 1.0) is None
    assert ratio(1.0, math.inf) is None
