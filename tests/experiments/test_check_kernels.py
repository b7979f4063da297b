"""The comparison logic of ``make check-kernels`` (benchmarks/check_kernels.py), without
running any kernel."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.check_kernels import (
    BASE_KERNELS,
    EXACT_PREFIX,
    compare,
    dump_policies,
    kernels_for,
    main,
    preset_variables,
    relative_difference,
)


def test_skylakex_only_where_the_cpu_has_avx512():
    plain = "processor\t: 0\nflags\t\t: fpu sse2 avx avx2 fma\n"
    wide = "processor\t: 0\nflags\t\t: fpu avx2 avx512f avx512dq\n"
    assert kernels_for(plain) == list(BASE_KERNELS) == ["Haswell", "Zen", "Sandybridge"]
    assert kernels_for(wide) == [*BASE_KERNELS, "SkylakeX"]
    assert kernels_for("") == list(BASE_KERNELS)
    # "avx512f" must be a flag, not part of another word or line.
    assert kernels_for("model name : avx512f-like\nflags : avx512fx\n") == list(BASE_KERNELS)


def test_preset_openblas_variables_are_reported_not_changed():
    env = {"OPENBLAS_L2_SIZE": "1048576", "OPENBLAS_CORETYPE": "", "PATH": "/bin"}
    assert preset_variables(env) == {"OPENBLAS_L2_SIZE": "1048576"}
    assert preset_variables({"OPENBLAS_CORETYPE": "Haswell"}) == {"OPENBLAS_CORETYPE": "Haswell"}
    assert env["OPENBLAS_L2_SIZE"] == "1048576" and "OPENBLAS_CORETYPE" in env


def test_relative_difference_is_norm_wise():
    assert relative_difference(2.0, 2.0) == 0.0
    assert relative_difference([[1.0, 100.0]], [[1.0 + 1e-5, 100.0]]) == pytest.approx(1e-7)
    assert relative_difference([0.0, 0.0], [0.0, 0.0]) == 0.0
    assert relative_difference(None, None) == 0.0
    for a, b in (([1.0], [1.0, 2.0]), (None, 1.0), ([math.nan], [math.nan]), (1.0, math.inf)):
        assert relative_difference(a, b) == math.inf


def _design(gamma, k0):
    return {"gamma": gamma, "K": {"Ac": [[0.5, k0]], "Dc": [[1.0]]}}


def test_compare_flags_the_quantity_and_the_kernel_that_differ():
    dumps = {
        "Haswell": {"lqg": _design(None, 0.2), "hinf": {"gamma": 4.0, "K": [[1.0, 2.0]]}},
        "Zen": {"lqg": _design(None, 0.2), "hinf": {"gamma": 4.0, "K": [[1.0, 2.0]]}},
        "Sandybridge": {"lqg": _design(None, 0.2 + 1e-3), "hinf": {"gamma": 4.0 * (1 + 1e-7)}},
    }
    rows = {(r["design"], r["quantity"]): r for r in compare(dumps)}
    assert set(rows) == {
        ("lqg", "gamma"),
        ("lqg", "K.Ac"),
        ("lqg", "K.Dc"),
        ("hinf", "gamma"),
        ("hinf", "K"),
    }
    assert rows["lqg", "gamma"]["ok"] and rows["lqg", "K.Dc"]["ok"]
    bad = rows["lqg", "K.Ac"]
    assert not bad["ok"] and bad["worst"] == "Sandybridge"
    assert bad["max_rel"] == pytest.approx(1e-3 / 0.5)
    assert rows["hinf", "gamma"]["ok"] and rows["hinf", "gamma"]["max_rel"] == pytest.approx(1e-7)
    # A quantity one kernel did not produce is a difference, not a silent pass.
    assert not rows["hinf", "K"]["ok"] and rows["hinf", "K"]["max_rel"] == math.inf


def test_compare_with_a_tighter_tolerance_and_a_missing_design():
    dumps = {"Haswell": {"a": {"gamma": 1.0}}, "Zen": {"a": {"gamma": 1.0 + 1e-9}, "b": {}}}
    rows = compare(dumps, rtol=1e-10)
    assert [(r["design"], r["quantity"], r["ok"]) for r in rows] == [("a", "gamma", False)]
    assert compare({}) == []
    one = compare({"Haswell": {"a": {"gamma": 1.0}}})
    assert one == [
        {
            "design": "a",
            "quantity": "gamma",
            "max_rel": 0.0,
            "worst": "Haswell",
            "rtol": 1e-6,
            "ok": True,
        }
    ]


def test_built_policies_must_agree_exactly():
    # a last-bit difference passes for a design, fails for a built policy
    a, b = {"K": [[0.1, 0.2]]}, {"K": [[0.1, 0.2 + 2**-55]]}
    dumps = {
        "Haswell": {"lqr": a, f"{EXACT_PREFIX}lqr": {"matrices": a}},
        "Sandybridge": {"lqr": b, f"{EXACT_PREFIX}lqr": {"matrices": b}},
    }
    rows = {r["design"]: r for r in compare(dumps)}
    assert 0 < rows["lqr"]["max_rel"] < 1e-15 and rows["lqr"]["ok"]
    exact = rows[f"{EXACT_PREFIX}lqr"]
    assert exact["quantity"] == "matrices.K" and exact["rtol"] == 0.0 and not exact["ok"]
    same = compare({"Haswell": {f"{EXACT_PREFIX}lqr": a}, "Zen": {f"{EXACT_PREFIX}lqr": a}})
    assert [r["ok"] for r in same] == [True]


def test_dump_policies_holds_every_baseline_and_its_actions():
    steps, rows = 3, 2
    dump = dump_policies(steps=steps, rows=rows)
    assert {name.removeprefix(EXACT_PREFIX) for name in dump} == {
        "hinf",
        "hinf-ideal",
        "lqr",
        "lqg",
        "lqg-track",
        "hinf-pole",
        "hinf-delay",
        "swingup",
    }
    lqg = dump[f"{EXACT_PREFIX}lqg"]
    assert set(lqg["matrices"]) == {"Ac", "Bc", "Cc", "Dc", "rest"}
    assert np.asarray(lqg["actions"]).shape == (steps, rows, 1)
    assert np.all(np.abs(np.asarray(lqg["actions"])) <= 1.0)
    assert {"Bcmd", "Dcmd"} <= set(dump[f"{EXACT_PREFIX}lqg-track"]["matrices"])
    assert np.all(np.isfinite(np.asarray(dump[f"{EXACT_PREFIX}swingup"]["actions"])))


def test_unknown_kernel_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--kernel", "Pentium4"])
    assert exc.value.code == 2
    assert "unknown kernel" in capsys.readouterr().err
