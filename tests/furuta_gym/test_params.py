import dataclasses
import math

import numpy as np
import pytest

from furuta_gym.linear import (
    PUBLISHED_A,
    PUBLISHED_B1,
    PUBLISHED_B2,
    fit_to_published,
    reduced_model,
)
from furuta_gym.params import FurutaParams

PUBLISHED = (PUBLISHED_A, PUBLISHED_B1, PUBLISHED_B2)


def max_rel_error(params: FurutaParams) -> float:
    worst = 0.0
    for model, published in zip(
        reduced_model(params), (PUBLISHED_A, PUBLISHED_B1, PUBLISHED_B2), strict=False
    ):
        nz = published != 0.0
        assert np.all(model[~nz] == 0.0)
        worst = max(worst, float(np.max(np.abs(model[nz] / published[nz] - 1.0))))
    return worst


def test_table2_values_and_derived_quantities():
    P = FurutaParams.table2()
    assert (P.m_r, P.m_w, P.y_m, P.y_r, P.L_r) == (0.039, 0.018, 0.39, 0.43, 0.47)
    assert (P.R_w, P.J1, P.R_h, P.c1, P.g) == (0.025, 0.003, 0.194, 3.5e-3, 9.8)
    # Hand-computed from the section 3 formulas.
    assert P.m == pytest.approx(0.057)
    assert P.l_cg == pytest.approx((0.039 * (0.43 - 0.235) + 0.018 * 0.39) / 0.057)
    assert P.J_x == pytest.approx(0.039 * 0.47**2 / 12 + 0.018 * 0.025**2 / 4)
    assert P.J_y == pytest.approx(0.018 * 0.025**2 / 4)
    assert P.J_z == pytest.approx(0.039 * 0.47**2 / 12 + 0.018 * 0.025**2 / 2)
    assert P.J1_bar == pytest.approx(0.003 + 0.057 * 0.194**2)
    assert P.Jz_bar == pytest.approx(P.J_z + 0.057 * P.l_cg**2)
    assert P.Jx_bar == pytest.approx(P.J_x + 0.057 * P.l_cg**2)
    assert P.p == pytest.approx(P.Jz_bar * (P.J1_bar + P.J_y) - (0.057 * 0.194 * P.l_cg) ** 2)


def test_table2_is_off_the_published_matrices_but_paper_fit_is_within_half_a_percent():
    # Table 2 as printed: B2[0] = 298.5 against the published 318.7.
    _, _, B2 = reduced_model(FurutaParams.table2())
    assert B2[0, 0] == pytest.approx(298.5, abs=0.1)
    assert 0.05 < max_rel_error(FurutaParams.table2()) < 0.09
    assert max_rel_error(FurutaParams.paper_fit()) < 0.005


def test_paper_fit_is_what_the_documented_fit_finds():
    fitted, err = fit_to_published(("J1", "c1", "m_r"))
    assert err < 0.001
    paper = FurutaParams.paper_fit()
    for name in ("J1", "c1", "m_r"):
        assert getattr(paper, name) == pytest.approx(getattr(fitted, name), rel=1e-3)


def test_added_mass_moves_the_centre_of_mass():
    P = FurutaParams.table2(m_a=0.01, y_a=0.39)
    assert P.m == pytest.approx(0.067)
    assert P.l_cg > FurutaParams.table2().l_cg


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("m_r", 0.0),
        ("m_w", -0.01),
        ("L_r", 0.0),
        ("J1", -1e-3),
        ("R_h", 0.0),
        ("c1", -1e-4),
        ("c2", -1.0),
        ("m_a", -0.1),
        ("g", math.nan),
        ("y_m", math.inf),
        ("J1", "0.003"),
    ],
)
def test_invalid_values_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        FurutaParams.table2(**{field: value})


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        FurutaParams.table2().m_r = 1.0  # type: ignore[misc]


def test_centre_of_mass_below_pivot_is_rejected():
    with pytest.raises(ValueError, match="l_cg"):
        FurutaParams.table2(y_r=0.1, m_w=1e-6, y_m=1e-6)
