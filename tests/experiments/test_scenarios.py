import json
import math

import numpy as np
import pytest

from experiments.scenarios import (
    FAMILIES,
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
        for s in family.levels:
            assert s.seed == operator.seed and s.episodes == operator.episodes
            changed = set(s.options) - set(operator.options)
            assert len(changed) <= 1, (s.name, changed)
    for name in ("m_r", "m_w", "L_r", "y_m", "R_h", "J1", "c1"):
        low, mid, high = FAMILIES[name].levels
        assert low.options["params"].replace(**{name: getattr(nominal, name)}) == nominal
        assert getattr(low.options["params"], name) == pytest.approx(0.75 * getattr(nominal, name))
        assert getattr(high.options["params"], name) == pytest.approx(1.25 * getattr(nominal, name))
        assert mid.key() == get_scenario("operator").key()
    assert get_scenario("delay@20ms").options["measurement_delay"] == 2
    assert get_scenario("delay@10ms").options["measurement_delay"] == 1
    assert get_scenario("w0@-50%").options["mdc"] == {"w0": 2.5e-3}
    added = get_scenario("m_a@10g").options["params"]
    assert added.m_a == pytest.approx(0.010) and added.y_a == pytest.approx(0.30)
    assert get_scenario("c2@0.5mNm").options["params"].c2 == pytest.approx(5e-4)
    assert get_scenario("angle_noise@2mrad").options["angle_noise_std"] == pytest.approx(2e-3)
    assert get_scenario("torque_noise@20mNm").options["torque_noise_std"] == pytest.approx(0.02)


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
    assert names == ["delay@0ms", "delay@10ms", "delay@20ms", "operator"]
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


# ------------------------------------------------------------------ swing-up (issue 16)
def test_swingup_scenarios_are_apart_from_the_holding_comparison():
    from experiments.scenarios import SWINGUP, SWINGUP_MONTECARLO, SWINGUP_SCENARIOS

    assert not set(SWINGUP_SCENARIOS) & set(SCENARIOS)  # "all" stays the holding comparison
    names = [s.name for s in resolve_scenarios(["swingup-all"])]
    assert names[0] == "swingup" and names[-1] == "swingup-montecarlo" and len(names) == 7
    assert get_scenario("swingup") is SWINGUP and SWINGUP.task == "swingup"
    torque = [s.options.get("torque_limit", 0.2) for s in resolve_scenarios(["swingup_torque"])]
    assert torque == [0.05, 0.1, 0.15, 0.2, 0.3]
    assert get_scenario("swingup_torque@0.2Nm").key() == SWINGUP.key()  # the nominal level
    assert SWINGUP_MONTECARLO.sensor_levels == MONTECARLO.sensor_levels
    assert "commands" not in SWINGUP_MONTECARLO.options and SWINGUP_MONTECARLO.seed != SWINGUP.seed
    for s in SWINGUP_SCENARIOS.values():
        for options, _ in s.episode_groups(3):
            assert FurutaConfig.from_options(task="swingup", **options).theta1_limit > 6.28
