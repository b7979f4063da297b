import math

import numpy as np
import pytest

from experiments.protocol.aggregate import summarize_sets
from experiments.protocol.ranking import distinct_conditions, rank_policies
from experiments.protocol.scenarios import get_scenario
from experiments.protocol.stats import better_direction
from experiments.report.writer import leaderboard
from experiments.run.rollout import EpisodeSet, PolicySpec, evaluate, parse_policy
from furuta_gym.metrics import METRICS, SURVIVOR_METRICS


def episode_set(policy, scenario, source=None, **values):
    n = len(next(iter(values.values())))
    metrics = {m: np.full(n, math.nan) for m in METRICS}
    defaults = {"fell": 0.0, "held": 1.0, "steady_rms_theta2": 0.2, "rms_tracking": 15.0}
    for m, v in defaults.items():
        metrics[m] = np.full(n, v)
    for m, v in values.items():
        metrics[m] = np.asarray(v, dtype=float)
    if "navigated" not in values:  # no commands: navigated is held
        metrics["navigated"] = metrics["held"].copy()
    return EpisodeSet(
        scenario=scenario,
        policy=policy,
        source=source or policy,
        train_seed=None,
        episode=np.arange(n),
        seed=np.arange(n),
        steps=np.full(n, 100),
        metrics=metrics,
    )


def test_order_is_falls_then_held_then_tracking_and_ties_are_reported():
    scenarios = [get_scenario("operator"), get_scenario("hold")]
    n = 40
    rng = np.random.default_rng(0)
    sets, specs = [], []
    plans = {
        "falls": {"fell": (rng.random(n) < 0.5).astype(float)},
        "cycle": {"held": np.zeros(n), "rms_tracking": np.full(n, 5.0)},  # tracks well, not held
        "good": {"rms_tracking": 15.0 + rng.normal(0, 1, n)},
        "twin": {"rms_tracking": 15.0 + rng.normal(0, 1, n)},  # indistinguishable from good
        "slow": {"rms_tracking": 25.0 + rng.normal(0, 1, n)},
    }
    for name, values in plans.items():
        specs.append(PolicySpec(name, "baseline", (name,)))
        for s in scenarios:
            v = dict(values)
            if "fell" in v:
                v["held"] = 1.0 - v["fell"]
            sets.append(episode_set(name, s.name, **v))
    board = rank_policies(sets, specs, scenarios)
    order = [e["policy"] for e in board]
    assert set(order[:2]) == {"good", "twin"}
    assert order[2:] == ["slow", "cycle", "falls"]
    assert board[1]["tied_with_above"] and board[1]["rank"] == board[0]["rank"] == 1
    assert not board[2]["tied_with_above"] and board[2]["rank"] == 3
    assert board[0]["p_better_than_next"] < 0.95 <= board[2]["p_better_than_next"]
    assert board[-1]["p_better_than_next"] is None
    falls = board[-1]["criteria"]["fall_rate"]
    assert falls["ci_low"] < falls["value"] < falls["ci_high"]
    # A zero fall rate still has a nonzero upper bound (Wilson).
    assert board[0]["criteria"]["fall_rate"]["ci_high"] > 0


def test_each_distinct_condition_counts_once():
    # operator and every family's nominal level are the same episodes: one condition.
    scenarios = [get_scenario(n) for n in ("operator", "m_w@0%", "w0@0%", "m_w@+20%")]
    assert [c.name for c in distinct_conditions(scenarios)] == ["operator", "m_w@+20%"]
    sets = []
    for s in scenarios:
        fell = np.ones(10) if s.name == "m_w@+20%" else np.zeros(10)
        sets.append(episode_set("p", s.name, fell=fell, held=1 - fell))
    board = rank_policies(sets, [PolicySpec("p", "baseline", ("p",))], scenarios)
    assert board[0]["conditions"] == 2
    assert board[0]["fall_rate"] == pytest.approx(0.5)  # not 1/4 as when rows are averaged


@pytest.fixture(scope="module")
def evaluated():
    specs = [parse_policy(p) for p in ("hinf", "lqr", "zero")]
    scenarios = [get_scenario(n) for n in ("hold", "pulses", "operator")]
    sets = evaluate(specs, scenarios, 3, progress=False)
    return specs, scenarios, sets


def test_zero_ranks_last_on_every_scenario(evaluated):
    specs, scenarios, sets = evaluated
    for s in scenarios:
        board = rank_policies([x for x in sets if x.scenario == s.name], specs, [s])
        assert board[-1]["policy"] == "zero", s.name
        assert not board[-1]["tied_with_above"], s.name
    rows = summarize_sets(sets, specs, scenarios)
    board = leaderboard(rows, specs, sets=sets, scenarios=scenarios)
    assert board[-1]["policy"] == "zero" and board[-1]["rank"] == 3


def test_no_falling_policy_has_a_better_cell_than_a_surviving_one(evaluated):
    specs, scenarios, sets = evaluated
    rows = summarize_sets(sets, specs, scenarios)
    cells = {(r["policy"], r["scenario"], r["metric"]): r for r in rows}
    for s in scenarios:
        assert cells[("zero", s.name, "fell")]["mean"] == 1.0
        for survivor in ("hinf", "lqr"):
            assert cells[(survivor, s.name, "fell")]["mean"] == 0.0
            for m in METRICS:
                z, h = cells[("zero", s.name, m)]["mean"], cells[(survivor, s.name, m)]["mean"]
                if m in SURVIVOR_METRICS:
                    assert math.isnan(z), (s.name, m)  # no value, never a better one
                    assert cells[("zero", s.name, m)]["n_valid"] == 0
                    assert cells[("zero", s.name, m)]["ratio"] is None
                elif math.isfinite(h):
                    worse = z >= h if better_direction(m) == "lower" else z <= h
                    assert worse, (s.name, m, z, h)
        paired = cells[("zero", s.name, "fell")]["paired"]["hinf"]
        assert paired["losses"] == 3 and paired["wins"] == 0 and paired["diff"] == 1.0


def test_swing_up_scenarios_rank_by_swung_up_then_cable_then_time():
    scenarios = [get_scenario("swingup"), get_scenario("swingup_delay@20ms")]
    hopeless = get_scenario("swingup_torque@0.05Nm")  # where no policy swings up
    n = 40
    rng = np.random.default_rng(1)

    def values(up, fell=0.0, t_up=3.0, work=2.0):
        up = np.broadcast_to(np.asarray(up, dtype=float), (n,)).copy()
        fell = np.broadcast_to(np.asarray(fell, dtype=float), (n,)).copy()
        t = np.where(up > 0, t_up, math.nan)
        return {
            "swung_up": up,
            "fell": fell,
            "held": np.zeros(n),
            "time_to_upright": t,
            "work": np.where(fell > 0, math.nan, work),
        }

    plans = {
        "fast": values(1.0, t_up=2.5 + rng.normal(0, 0.05, n)),
        "slow": values(1.0, t_up=4.0 + rng.normal(0, 0.05, n), work=0.5),
        "half": values((np.arange(n) % 2).astype(float), t_up=1.0),  # fastest, half the time
        "cable": values(0.0, fell=(np.arange(n) % 2).astype(float)),
        "stuck": values(0.0),
    }
    sets, specs = [], []
    for name, v in plans.items():
        specs.append(PolicySpec(name, "baseline", (name,)))
        sets += [episode_set(name, s.name, **v) for s in scenarios]
        sets.append(episode_set(name, hopeless.name, **values(0.0)))
    scenarios.append(hopeless)
    board = rank_policies(sets, specs, scenarios, task="swingup")
    assert [e["policy"] for e in board] == ["fast", "slow", "half", "stuck", "cable"]
    assert board[0]["swung_up_rate"] == pytest.approx(2 / 3)  # 1, 1 and 0 over 3 conditions
    assert board[2]["swung_up_rate"] == pytest.approx(1 / 3)
    assert board[-1]["fall_rate"] == pytest.approx(1 / 3) and "held_rate" not in board[0]
    # the hopeless condition is left out of the time, not infinite for everyone
    assert board[0]["criteria"]["time_to_upright"]["value"] == pytest.approx(2.5, abs=0.05)
    assert math.isinf(board[-2]["criteria"]["time_to_upright"]["value"])
    assert all(not e["tied_with_above"] for e in board[1:])
    # The holding rule ranks only holding scenarios: none here.
    assert rank_policies(sets, specs, scenarios) == []
    with pytest.raises(ValueError, match="unknown task"):
        rank_policies(sets, specs, scenarios, task="cartpole")


def test_upright_but_not_navigated_ranks_below_navigated_and_seeds_are_shown():
    # protocol v3: on the operator scenario a policy that holds the pendulum but lets the
    # disk run away (held, not navigated) is not a success, however well it holds.
    scenarios = [get_scenario("operator"), get_scenario("hold")]
    n = 20
    sets, specs = [], []
    plans = {
        "steers": {"rms_tracking": np.full(n, 20.0), "steady_rms_theta2": np.full(n, 0.3)},
        "ignores": {"rms_tracking": np.full(n, 80.0), "steady_rms_theta2": np.full(n, 0.01)},
    }
    for name, values in plans.items():
        specs.append(PolicySpec(name, "baseline", (name,)))
        for s in scenarios:
            v = dict(values)
            if name == "ignores" and s.name == "operator":
                v["navigated"] = np.zeros(n)
            sets.append(episode_set(name, s.name, **v))
    # an agent of three seeds: seed 2 steers only half the operator episodes
    seeds = ("a/seed0", "a/seed1", "a/seed2")
    specs.append(PolicySpec("agent", "agent", seeds))
    for i, src in enumerate(seeds):
        for s in scenarios:
            nav = np.ones(n)
            if i == 2 and s.name == "operator":
                nav[::2] = 0.0
            sets.append(episode_set("agent", s.name, source=src, navigated=nav))
    board = {e["policy"]: e for e in rank_policies(sets, specs, scenarios)}
    order = [e["policy"] for e in rank_policies(sets, specs, scenarios)]
    assert order.index("steers") < order.index("ignores")
    ignores = board["ignores"]
    assert ignores["held_rate"] == 1.0 and ignores["navigated_rate"] == pytest.approx(0.5)
    assert ignores["success_rate"] == ignores["navigated_rate"]
    assert ignores["criteria"]["not_navigated_rate"]["value"] == pytest.approx(0.5)
    assert ignores["seed_success_rates"] is None and ignores["worst_seed_success_rate"] is None
    agent = board["agent"]
    assert agent["seed_success_rates"] == pytest.approx([1.0, 1.0, 0.75])
    assert agent["worst_seed_success_rate"] == pytest.approx(0.75)
    assert agent["navigated_rate"] == pytest.approx((1.0 + 5 / 6) / 2)  # pooled
    assert agent["held_rate"] == 1.0


def test_navigated_never_exceeds_held_on_real_episodes(evaluated):
    specs, scenarios, sets = evaluated
    for s in sets:
        assert np.all(s.metrics["navigated"] <= s.metrics["held"]), (s.policy, s.scenario)
        if s.scenario == "hold":  # no commands: navigated is held
            assert np.array_equal(s.metrics["navigated"], s.metrics["held"])
    board = rank_policies(sets, specs, scenarios)
    for e in board:
        assert e["navigated_rate"] <= e["held_rate"]
