"""The committed designs (baselines/designs.py, designs.json): fresh designs agree with the
table, the policies run the table's exact bits, and other settings still compute."""

from __future__ import annotations

import json

import numpy as np
import pytest

import baselines.designs as designs
import baselines.regenerate as regenerate
from baselines.controllers import LQRController
from baselines.designs import (
    COMMITTED_DTS,
    RTOL,
    StaleDesignError,
    committed_table,
    frozen,
)
from baselines.lqg import LQGController, lqg_design
from baselines.lqr import lqr_gain
from baselines.regenerate import compute_designs, stale_rows
from experiments.run.policies import make_policy
from furuta_gym.envs import FurutaEnv, FurutaSwingUpEnv
from furuta_gym.linear import PUBLISHED_A, PUBLISHED_B2

DT = COMMITTED_DTS[0]
REALIZATION = ("Ac", "Bc", "Cc", "Dc")


def _bits(*arrays):
    return [np.ascontiguousarray(a, dtype=np.float64).tobytes() for a in arrays]


def test_the_table_equals_a_fresh_computation():
    # fails when a design changed and `python -m baselines.regenerate --write` was not run
    fresh = compute_designs()
    table = committed_table()
    assert set(fresh) == set(table)
    assert {name for name, _ in table} == {
        "lqr",
        "hinf-pole",
        "hinf-delay",
        "lqg",
        "lqg-track",
        "lqg-catch",
    }
    assert stale_rows(fresh, table) == []
    # the env's control period is the committed one
    assert FurutaEnv().unwrapped.config.dt == DT


def test_the_table_round_trips_exactly():
    doc = json.loads(designs.DESIGNS_PATH.read_text())
    for entry in doc["designs"]:
        for m in entry["matrices"].values():
            values = [float.fromhex(h) for h in m["hex"]]
            assert [v.hex() for v in values] == m["hex"]
            assert all(np.isfinite(values)) and len(values) == int(np.prod(m["shape"]))


@pytest.mark.parametrize(
    ("name", "env_cls"),
    [
        ("lqr", FurutaEnv),
        ("hinf-pole", FurutaEnv),
        ("hinf-delay", FurutaEnv),
        ("lqg", FurutaEnv),
        ("lqg-track", FurutaEnv),
        ("swingup", FurutaSwingUpEnv),
    ],
)
def test_policies_by_name_run_the_committed_bits(name, env_cls):
    policy = make_policy(name, env_cls())
    table = committed_table()
    if name in ("lqr", "hinf-pole"):
        assert _bits(policy.K.reshape(1, 3)) == _bits(table[(name, DT)]["K"])
        return
    ctrl = policy.catch if name == "swingup" else policy
    # lqg-track runs lqg's committed loop and its own committed reference matrices
    key = ("lqg-catch" if name == "swingup" else "lqg" if name == "lqg-track" else name, DT)
    stored = table[key]
    r = ctrl.realization
    assert _bits(*(getattr(r, m) for m in REALIZATION), ctrl._rest) == _bits(
        *(stored[m] for m in (*REALIZATION, "rest"))
    )
    if name == "lqg-track":
        ref = table[(name, DT)]
        assert sorted(ref) == sorted(ctrl._m)
        assert _bits(*(ctrl._m[m] for m in sorted(ref))) == _bits(*(ref[m] for m in sorted(ref)))
        assert _bits(ctrl._Fg[-2:, -2:]) == _bits(ref["coil"])
    if name == "swingup":
        assert _bits(*(getattr(policy._ss, m) for m in REALIZATION)) == _bits(
            *(stored[m] for m in REALIZATION)
        )


def test_a_setting_outside_the_table_computes():
    # another control period: the design computed, not looked up
    assert (LQGController.name, 0.02) not in committed_table()
    r = LQGController(dt=0.02).realization
    fresh = lqg_design(0.02)
    for m in REALIZATION:
        np.testing.assert_array_equal(getattr(r, m), getattr(fresh, m))
    # other parameters at the committed period are computed too
    r1 = LQGController(delay=1).realization
    assert r1.order == 6
    np.testing.assert_array_equal(r1.Ac, lqg_design(DT, delay=1).Ac)
    Q = np.diag([0.1, 1.0, 0.1])
    np.testing.assert_array_equal(
        LQRController(Q=Q).K, lqr_gain(PUBLISHED_A, PUBLISHED_B2, Q).reshape(3)
    )


def test_a_changed_design_raises_instead_of_keeping_stale_bits():
    K = committed_table()[("lqr", DT)]["K"]
    # within RTOL: the committed bits come back
    near = K * (1 + 0.1 * RTOL)
    assert _bits(frozen("lqr", DT, {"K": near})["K"]) == _bits(K)
    with pytest.raises(StaleDesignError, match=r"python -m baselines\.regenerate --write"):
        frozen("lqr", DT, {"K": K * (1 + 10 * RTOL)})
    with pytest.raises(StaleDesignError, match="matrices"):
        frozen("lqr", DT, {"K": K, "extra": K})
    # the returned arrays are copies: a caller cannot alter the table
    frozen("lqr", DT, {"K": K})["K"][0, 0] = 0.0
    assert committed_table()[("lqr", DT)]["K"][0, 0] != 0.0


def test_the_cli_checks_the_table(capsys):
    assert regenerate.main([]) == 0
    assert "agree" in capsys.readouterr().out
