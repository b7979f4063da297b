"""The certificate's verdict against the nonlinear env, and the sampled region of attraction."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from baselines.loop import certify_loop
from experiments.certify.roa import region_of_attraction, settle
from experiments.run.policies import BASELINES, make_policy
from furuta_gym.config import FurutaConfig

TILT = np.array([[0.0, 0.0, np.radians(1.0), 0.0]])


@pytest.mark.parametrize("name", ["hinf", "hinf-ideal", "lqr"])
def test_certificate_predicts_the_env(name: str) -> None:
    # Stable means θ2 settles below 0.1° within 5 s from a 1° tilt; unstable means it falls
    # or keeps oscillating (a limit cycle held by the torque limit). No quantization.
    verdicts = []
    for delay in range(4):
        options = {"measurement_delay": delay, "encoder_counts": 0}
        config = FurutaConfig(**options)
        ctrl = BASELINES[name][0](dt=config.dt).discrete_realization()
        cert = certify_loop(config, ctrl, delays_listed=0)
        labels, _ = settle(functools.partial(make_policy, name), TILT, env_options=options)
        assert (labels[0] == "settled") == cert.stable, (name, delay, labels[0])
        verdicts.append(cert.stable)
    assert verdicts[0]  # every baseline is stable without delay
    assert not verdicts[3]


def test_roa_map() -> None:
    roa = region_of_attraction(
        functools.partial(make_policy, "lqr"), n=3, theta2_max_deg=10.0, dtheta2_max_deg_s=30.0
    )
    assert roa.labels.shape == (3, 3)
    assert roa.settled[1, 1]  # from upright at rest
    assert 0.0 < roa.fraction <= 1.0
    zero = region_of_attraction(functools.partial(make_policy, "zero"), n=2)
    assert zero.fraction == 0.0 and set(zero.labels.ravel()) == {"fell"}


def test_settle_rejects_bad_states() -> None:
    with pytest.raises(ValueError, match="shape"):
        settle(functools.partial(make_policy, "lqr"), np.zeros((2, 3)))
