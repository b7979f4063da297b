"""Residual RL on the H∞ observer controller: training env, loaded policy, equivalences."""

from __future__ import annotations

import json

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from agents import load_policy, train
from agents.residual import FilteredBase, ResidualVecEnv, make_residual
from agents.vec_env import FurutaSB3VecEnv
from baselines.controllers import HInfObserverController

N = 3


def _hinf() -> HInfObserverController:
    return make_residual("hinf", dt=0.01, torque_limit=0.2)


@pytest.mark.parametrize("kind", ["native", "dummy"])
def test_zero_residual_is_the_hinf_closed_loop(kind):
    """With a zero policy the wrapped env runs exactly the H∞ controller, resets included."""
    kwargs = {"max_episode_steps": 40}

    def base():
        if kind == "native":
            return FurutaSB3VecEnv("FurutaHold-v0", N, env_kwargs=kwargs, seed=7, info_keys=())
        return make_vec_env("FurutaHold-v0", n_envs=N, seed=7, env_kwargs=kwargs)

    wrapped = ResidualVecEnv(base(), _hinf())
    plain, controller = base(), _hinf()
    obs_w, obs_p = wrapped.reset(), plain.reset()
    starts = np.ones(N, dtype=bool)
    zero = np.zeros((N, 1), dtype=np.float32)
    resets = 0
    for _ in range(100):  # 2.5 episodes: the compensator restarts with every episode
        action, _ = controller.predict(obs_p, episode_start=starts)
        obs_w, r_w, d_w, _ = wrapped.step(zero)
        obs_p, r_p, d_p, _ = plain.step(action)
        np.testing.assert_array_equal(obs_w, obs_p)
        np.testing.assert_array_equal(r_w, r_p)
        np.testing.assert_array_equal(d_w, d_p)
        starts = d_p
        resets += int(d_p.sum())
    assert resets == 2 * N


def test_residual_action_is_added_and_clipped():
    env = ResidualVecEnv(FurutaSB3VecEnv("FurutaHold-v0", 2, seed=0, info_keys=()), _hinf())
    sent = []
    inner_step_async = env.venv.step_async
    env.venv.step_async = lambda a: (sent.append(np.array(a)), inner_step_async(a))[1]
    obs = env.reset()
    reference = _hinf()
    base, _ = reference.predict(obs, episode_start=np.ones(2, dtype=bool))
    env.step(np.array([[0.25], [5.0]], dtype=np.float32))
    np.testing.assert_allclose(sent[0][0], np.clip(base[0] + 0.25, -1, 1), rtol=0, atol=1e-7)
    assert sent[0][1, 0] == 1.0  # clipped to the action space


def test_residual_run_loads_as_hinf_plus_residual(tmp_path, kit):
    grab = kit.Grab()
    run_dir = train(kit.tiny_config("ppo", tmp_path / "res", residual="hinf", callbacks=[grab]))
    meta = json.loads((run_dir / "metadata.json").read_text())
    assert meta["residual"] == "hinf"
    policy = load_policy(run_dir)
    model, stats = grab.model, grab.model.get_vec_normalize_env()

    # Step episodes with the loaded policy; alongside, compute hinf + the raw network by hand.
    env = FurutaSB3VecEnv("FurutaHold-v0", N, env_kwargs={"max_episode_steps": 30}, seed=11)
    reference = HInfObserverController.for_env(env)
    obs = env.reset()
    policy.reset()
    starts = np.ones(N, dtype=bool)
    differs = 0.0
    for _ in range(70):
        action, _ = policy.predict(obs, episode_start=starts)
        base, _ = reference.predict(obs, episode_start=starts)
        residual, _ = model.predict(stats.normalize_obs(obs), deterministic=True)
        np.testing.assert_array_equal(action, np.clip(base + residual, -1, 1))
        differs = max(differs, float(np.max(np.abs(action - base))))
        obs, _, starts, _ = env.step(action)
    assert differs > 0  # the residual is not zero
    # The compensator's memory: reset() and episode_start clear it, per row.
    obs_a, obs_b = obs, obs + np.float32(0.01)
    policy.reset()
    policy.predict(obs_a)
    continued = policy.predict(obs_b)[0]
    policy.reset()
    fresh = policy.predict(obs_b)[0]
    assert not np.array_equal(continued, fresh)
    policy.predict(obs_a)
    np.testing.assert_array_equal(policy.predict(obs_b, episode_start=np.ones(N, bool))[0], fresh)


def test_lqr_residual_base_and_raw_observations_under_a_history(tmp_path, kit):
    """--residual lqr adds LQR; with history and θ1 masked the base still reads raw sensors."""
    from baselines.controllers import LQRController

    assert isinstance(make_residual("lqr", dt=0.01, torque_limit=0.2), LQRController)
    options = {"mask_theta1": True, "history": 2}
    run_dir = train(kit.tiny_config("ppo", tmp_path / "lqr", residual="lqr", env_kwargs=options))
    policy = load_policy(run_dir)
    assert policy.metadata["residual"] == "lqr" and policy.metadata["observation"] == options
    raw = FurutaSB3VecEnv("FurutaHold-v0", N, seed=5, info_keys=())
    seen = FurutaSB3VecEnv("FurutaHold-v0", N, env_kwargs=options, seed=5, info_keys=())
    wrapped = ResidualVecEnv(
        seen, make_residual("lqr", dt=0.01, torque_limit=0.2), seen.venv.batch.obs.copy
    )
    controller = make_residual("lqr", dt=0.01, torque_limit=0.2)
    obs_r, _ = raw.reset(), wrapped.reset()
    zero = np.zeros((N, 1), dtype=np.float32)
    for _ in range(30):
        action, _ = controller.predict(obs_r)
        obs_r, *_ = raw.step(action)
        obs_s, *_ = wrapped.step(zero)
        np.testing.assert_array_equal(obs_s[:, 1:5], obs_r[:, 1:5])


def test_swingup_residual_starts_from_a_swing_up_and_fits_only_the_swing_up_env(tmp_path, kit):
    """--residual swingup: with a zero policy the training env swings up as the baseline does;
    the swing-up base refuses the holding envs and the holding bases the swing-up env."""
    from agents.errors import ConfigError
    from baselines.swingup import SwingUpController, SwingUpV1Controller

    swingup = make_residual("swingup", dt=0.01, torque_limit=0.2)
    assert isinstance(swingup, FilteredBase) and isinstance(swingup.controller, SwingUpController)
    v1 = make_residual("swingup-v1", dt=0.01, torque_limit=0.2)  # the shipped agent's base
    assert isinstance(v1, SwingUpV1Controller) and not isinstance(v1, SwingUpController)
    venv = FurutaSB3VecEnv("FurutaSwingUp-v0", N, seed=3, info_keys=())
    wrapped = ResidualVecEnv(venv, make_residual("swingup", dt=0.01, torque_limit=0.2))
    obs = wrapped.reset()
    assert np.all(np.abs(obs[:, 1]) > 3.0)  # hanging
    zero = np.zeros((N, 1), dtype=np.float32)
    for _ in range(500):  # the baseline is up after ~3.7 s
        obs, _, dones, _ = wrapped.step(zero)
        assert not dones.any()
    assert np.all(np.abs(obs[:, 1]) < np.radians(1.0))
    for env_id, base in (
        ("FurutaHold-v0", "swingup"),
        ("FurutaHold-v0", "swingup-v1"),
        ("FurutaSwingUp-v0", "lqr"),
    ):
        with pytest.raises(ConfigError, match="does not fit"):
            kit.tiny_config("ppo", tmp_path / base, env_id=env_id, residual=base).validate()
    run_dir = train(
        kit.tiny_config("ppo", tmp_path / "up", env_id="FurutaSwingUp-v0", residual="swingup")
    )
    policy = load_policy(run_dir)
    assert policy.metadata["residual"] == "swingup"
    assert isinstance(policy.residual, FilteredBase)
    assert isinstance(policy.residual.controller, SwingUpController)
