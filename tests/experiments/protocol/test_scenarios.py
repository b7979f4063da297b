import json
import math

import numpy as np
import pytest

from experiments.protocol.scenarios import (
    FAMILIES,
    LEVEL_EPISODES,
    MAIN,
    MONTECARLO,
    QUICK_SCENARIOS,
    SCENARIOS,
    get_scenario,
    resolve_scenarios,
)
from furuta_gym.config import FurutaConfig
from furuta_gym.params import FurutaParams


def test_every_scenario_is_a_valid_env_config_with_a_description():
    for s in SCENARIOS.values():
        for options, idx in s.episode_groups(4):
            config = FurutaConfig.from_options(task=s.task, **options)
            assert config.control_hz == 100.0 and config.torque_limit == 0.2  # same for all
            assert len(idx) >= 1
        assert s.description and " " not in s.name
        json.dumps(s.describe())  # JSON-able


def test_main_scenarios_are_the_issues():
    hold, pulses, operator = MAIN
    assert (hold.name, hold.env_id, hold.options) == ("hold", "FurutaHold-v0", {})
    assert pulses.options == {"commands": "pulses", "init_tilt": 0.005}
    assert operator.options == {"commands": "operator"} and operator.env_id == "FurutaNav-v0"
    assert len({s.seed for s in (*MAIN, MONTECARLO)}) == 4


def test_families_change_one_thing_and_their_nominal_level_is_operator():
    operator = get_scenario("operator")
    nominal = FurutaParams.table2()
    for family in FAMILIES.values():
        keys = [s.key() for s in family.levels]
        assert keys.count(operator.key()) == 1, family.name  # exactly one nominal level
        assert family.values == sorted(family.values)
        # Breaking-point sweeps: 21 levels (delay: 0-40 ms in whole 10 ms control steps).
        assert len(family.levels) == (
            5 if family.name == "delay" else 22 if family.name == "w0" else 21
        )
        for s in family.levels:
            assert s.seed == operator.seed and s.episodes == LEVEL_EPISODES
            changed = set(s.options) - set(operator.options)
            assert len(changed) <= 1, (s.name, changed)
    ranges = {"m_r": (0.5, 2.5), "m_w": (0.5, 2.5), "L_r": (0.85, 1.85), "y_m": (0.4, 1.2)}
    ranges |= {"R_h": (0.5, 1.5), "J1": (0.5, 2.5), "c1": (0.0, 4.0)}
    for name, (low_factor, high_factor) in ranges.items():
        levels = FAMILIES[name].levels
        low, high = levels[0], levels[-1]
        assert low.options["params"].replace(**{name: getattr(nominal, name)}) == nominal
        assert getattr(low.options["params"], name) == pytest.approx(
            low_factor * getattr(nominal, name)
        )
        assert getattr(high.options["params"], name) == pytest.approx(
            high_factor * getattr(nominal, name)
        )
    # The physics stays meaningful: the weight on the rod, the rod longer than y_m.
    assert max(s.options.get("params", nominal).y_m for s in FAMILIES["y_m"].levels) <= nominal.L_r
    assert min(s.options.get("params", nominal).L_r for s in FAMILIES["L_r"].levels) >= nominal.y_m
    assert get_scenario("delay@40ms").options["measurement_delay"] == 4
    assert get_scenario("delay@10ms").options["measurement_delay"] == 1
    assert get_scenario("w0@-100%").options["mdc"] == {"w0": 0.0}
    assert get_scenario("w0@+200%").options["mdc"] == {"w0": pytest.approx(15e-3)}
    added = get_scenario("m_a@100g").options["params"]
    assert added.m_a == pytest.approx(0.100) and added.y_a == pytest.approx(0.30)
    assert get_scenario("c2@5mNm").options["params"].c2 == pytest.approx(5e-3)
    assert get_scenario("angle_noise@10mrad").options["angle_noise_std"] == pytest.approx(1e-2)
    assert get_scenario("torque_noise@100mNm").options["torque_noise_std"] == pytest.approx(0.1)


def test_montecarlo_draws_sensors_per_episode_from_its_seed():
    groups = MONTECARLO.episode_groups(40)
    assert sorted(np.concatenate([i for _, i in groups]).tolist()) == list(range(40))
    assert len(groups) > 5  # the settings vary between episodes
    settings = {}
    for options, idx in groups:
        for i in idx:
            settings[int(i)] = tuple(options[k] for k in MONTECARLO.sensor_levels)
    # Episode i's draw does not depend on how many episodes are run, and repeats exactly.
    for options, idx in MONTECARLO.episode_groups(7):
        for i in idx:
            assert settings[int(i)] == tuple(options[k] for k in MONTECARLO.sensor_levels)
    for k, values in MONTECARLO.sensor_levels.items():
        assert {s[list(MONTECARLO.sensor_levels).index(k)] for s in settings.values()} <= set(
            values
        )
    ranges = dict(
        (n, (lo, hi))
        for n, lo, hi in FurutaConfig.from_options(task="nav", **groups[0][0]).param_ranges
    )
    assert ranges["w0"] == (2.5e-3, 7.5e-3) and ranges["m_a"] == (0.0, 0.02)
    assert ranges["J1"][0] == pytest.approx(0.75 * 3e-3)


def test_seeds_are_the_base_plus_the_episode_index():
    s = get_scenario("hold")
    np.testing.assert_array_equal(s.episode_seeds(3), [100_000, 100_001, 100_002])
    with pytest.raises(ValueError, match="positive"):
        s.episode_seeds(0)


def test_resolve_expands_families_and_groups_without_duplicates():
    names = [s.name for s in resolve_scenarios(["delay", "operator", "delay@10ms"])]
    assert names == [
        "delay@0ms",
        "delay@10ms",
        "delay@20ms",
        "delay@30ms",
        "delay@40ms",
        "operator",
    ]
    assert [s.name for s in resolve_scenarios(["main"])] == ["hold", "pulses", "operator"]
    assert [s.name for s in resolve_scenarios(["quick"])] == list(QUICK_SCENARIOS)
    assert len(resolve_scenarios(["all"])) == len(SCENARIOS)
    with pytest.raises(ValueError, match="unknown scenario 'holdd'"):
        resolve_scenarios(["holdd"])
    with pytest.raises(ValueError, match="no scenario"):
        resolve_scenarios([])


def test_the_nominal_params_are_table2():
    assert not any(
        isinstance(s.options.get("params"), FurutaParams)
        and s.options["params"] == FurutaParams.table2()
        for s in SCENARIOS.values()
    )  # a level that changes nothing uses no params option, so its key is operator's
    assert math.isclose(get_scenario("R_h@+25%").options["params"].R_h, 1.25 * 0.194)


def test_the_pulses_description_lists_the_presses_the_env_plays():
    import gymnasium as gym

    from baselines.controllers import HInfObserverController
    from experiments.protocol.scenarios import get_scenario

    scenario = get_scenario("pulses")
    assert "R R L L R R (2 s presses, 1.5 s apart)" in scenario.description
    env = gym.make(scenario.env_id, **scenario.options)
    policy = HInfObserverController.for_env(env)
    obs, _ = env.reset(seed=scenario.seed)
    presses, previous, done = [], 0.0, False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        if info["command"] != previous and info["command"] != 0.0:
            presses.append("R" if info["command"] > 0 else "L")
        previous, done = info["command"], terminated or truncated
    assert not terminated and " ".join(presses) in scenario.description


def test_scenario_seeds_must_stay_in_the_evaluation_range():
    from experiments.protocol.scenarios import Scenario

    with pytest.raises(ValueError, match="reserved for training"):
        Scenario("x", "x", "FurutaHold-v0", {}, episodes=10, seed=2**31 - 5)
    s = Scenario("x", "x", "FurutaHold-v0", {}, episodes=1, seed=2**31 - 5)
    with pytest.raises(ValueError, match="reserved for training"):
        s.episode_seeds(10)


# ------------------------------------------------------------------ swing-up (issue 16)
def test_swingup_scenarios_are_apart_from_the_holding_comparison():
    from experiments.protocol.scenarios import SWINGUP, SWINGUP_MONTECARLO, SWINGUP_SCENARIOS

    assert not set(SWINGUP_SCENARIOS) & set(SCENARIOS)  # "all" stays the holding comparison
    names = [s.name for s in resolve_scenarios(["swingup-all"])]
    assert names[0] == "swingup" and names[-1] == "swingup-montecarlo" and len(names) == 13
    assert get_scenario("swingup") is SWINGUP and SWINGUP.task == "swingup"
    torque = [s.options.get("torque_limit", 0.2) for s in resolve_scenarios(["swingup_torque"])]
    assert torque == [0.05, 0.1, 0.15, 0.2, 0.3]
    assert get_scenario("swingup_torque@0.2Nm").key() == SWINGUP.key()  # the nominal level
    assert get_scenario("swingup_delay@20ms").options == {"measurement_delay": 2}
    assert get_scenario("swingup_R_h@0%").key() == SWINGUP.key()
    assert get_scenario("swingup_R_h@+25%").options["params"].R_h == pytest.approx(1.25 * 0.194)
    assert SWINGUP_MONTECARLO.sensor_levels == MONTECARLO.sensor_levels
    assert "commands" not in SWINGUP_MONTECARLO.options and SWINGUP_MONTECARLO.seed != SWINGUP.seed
    for s in SWINGUP_SCENARIOS.values():
        for options, _ in s.episode_groups(3):
            assert FurutaConfig.from_options(task="swingup", **options).theta1_limit > 6.28
