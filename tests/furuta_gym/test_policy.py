"""furuta_gym.policy.Policy: every baseline, the residual bases and a shipped agent satisfy it."""

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401
from furuta_gym.policy import Policy


class _PredictOnly:
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(observation), 1), dtype=np.float32), state


def test_an_object_without_reset_is_not_a_policy():
    assert not isinstance(_PredictOnly(), Policy)
    assert not isinstance(object(), Policy)


def _check(policy, env_id):
    """The documented shapes: (n_obs,) -> (1,), (N, n_obs) -> (N, 1), float32 in [-1, 1]."""
    assert isinstance(policy, Policy)
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    policy.reset()
    action, _ = policy.predict(obs, deterministic=True)
    assert action.shape == (1,) and action.dtype == np.float32
    policy.reset()
    batch = np.stack([obs, obs, obs])
    actions, _ = policy.predict(batch, episode_start=np.ones(3, dtype=bool))
    assert actions.shape == (3, 1) and actions.dtype == np.float32
    assert np.all(np.abs(actions) <= 1.0)
    # Row 0 is the single call's episode (a network's batched matmul may differ by an ulp).
    np.testing.assert_allclose(actions[0], action, rtol=1e-6, atol=1e-7)
    env.close()


def test_every_baseline_class_is_a_policy():
    from experiments.run.policies import BASELINES

    assert len(BASELINES) >= 8
    for name, (cls, _) in BASELINES.items():
        assert issubclass(cls, Policy), name


# The cheap ones are built and played (the LMI designs' own tests play the others).
@pytest.mark.parametrize("name", ["hinf", "hinf-ideal", "lqr", "zero", "swingup"])
def test_baselines_have_the_documented_shapes(name):
    from experiments.run.policies import make_policy

    env_id = "FurutaSwingUp-v0" if name == "swingup" else "FurutaHold-v0"
    _check(make_policy(name, gym.make(env_id)), env_id)


def test_every_residual_base_is_a_baseline_and_the_cheap_ones_are_policies():
    from agents.residual import RESIDUALS, FilteredBase, make_residual
    from baselines.swingup import SwingUpV1Controller
    from experiments.run.policies import BASELINES

    # swingup-v1 (issue 16's swing-up, the shipped ppo-residual-swingup's base) is a
    # residual base only, not a baseline of its own; swingup-pump is swingup, the residual
    # gated off while it catches.
    assert set(RESIDUALS) - {"swingup-v1", "swingup-pump"} <= set(BASELINES)
    for name in ("lqr", "swingup", "swingup-pump", "swingup-v1"):
        base = make_residual(name, dt=0.01, torque_limit=0.2)
        cls = SwingUpV1Controller if name == "swingup-v1" else BASELINES[name.split("-")[0]][0]
        # (swingup's catch filter is fed the applied torque: FilteredBase holds it)
        assert isinstance(base.controller if isinstance(base, FilteredBase) else base, cls)
        _check(base, "FurutaHold-v0" if name == "lqr" else "FurutaSwingUp-v0")


def test_a_loaded_shipped_residual_agent_is_a_policy():
    from agents import load_policy
    from agents.pretrained import shipped

    run = shipped()["ppo-residual-lqr"][0]
    policy = load_policy(run)
    assert isinstance(policy.residual, Policy)
    _check(policy, policy.metadata["env_id"])
