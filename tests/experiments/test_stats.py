import math

import numpy as np
import pytest

from experiments.stats import (
    LOWER_IS_WORSE,
    bootstrap_ci,
    cvar,
    ratio,
    summarize,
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


def test_stratified_bootstrap_keeps_the_seeds_weights():
    # Two seeds with constant but different values: resampling within each seed cannot
    # change the pooled mean, so the stratified interval collapses to it.
    low, high = bootstrap_ci([[0.0] * 10, [1.0] * 30])
    assert low == pytest.approx(0.75) and high == pytest.approx(0.75)
    # Unstratified resampling of the same pooled values would vary.
    low, high = bootstrap_ci([[0.0] * 10 + [1.0] * 30])
    assert low < 0.75 < high


def test_summarize_pools_seeds_and_reports_seed_means():
    out = summarize([[1.0, 2.0, 3.0], [2.0, 3.0, math.nan], [4.0, 5.0, 6.0]], "rms_theta2")
    assert out["n"] == 9 and out["n_valid"] == 8
    assert out["mean"] == pytest.approx(26.0 / 8)
    assert out["seed_means"] == pytest.approx([2.0, 2.5, 5.0])
    m, s = np.mean([2.0, 2.5, 5.0]), np.std([2.0, 2.5, 5.0], ddof=1)
    half = 4.302652729911275 * s / math.sqrt(3)  # t_{0.975, 2}
    assert out["seed_ci_low"] == pytest.approx(m - half)
    assert out["seed_ci_high"] == pytest.approx(m + half)
    assert out["cvar10"] == 6.0 and out["worse"] == "higher"
    single = summarize([[0.5, 0.7]], "agreement")
    assert "seed_means" not in single and single["cvar10"] == 0.5
    empty = summarize([[math.nan, math.nan]], "agreement")
    assert empty["n_valid"] == 0 and math.isnan(empty["mean"])


def test_ratio_is_undefined_against_zero_or_nan():
    assert ratio(2.0, 4.0) == 0.5
    assert ratio(1.0, 0.0) is None
    assert ratio(math.nan, 1.0) is None
    assert ratio(1.0, math.inf) is None
