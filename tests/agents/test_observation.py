"""load_policy applies the run's observation options (θ1 masking, history) as training did."""

import math

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401
from agents import load_policy, train
from agents.train import selection_key

OPTIONS = {"mask_theta1": True, "history": 2}


@pytest.fixture(scope="module")
def run(tmp_path_factory, kit):
    out = tmp_path_factory.mktemp("obs") / "run"
    return train(kit.tiny_config("ppo", out, env_kwargs=dict(OPTIONS)))


def test_metadata_records_the_observation_options(run):
    policy = load_policy(run)
    assert policy.metadata["observation"] == OPTIONS
    assert policy.model.observation_space.shape == (12,)


def _plays_like_the_model(policy, raw, seen, seed, steps):
    """Step ``raw`` (raw observations, given to the loaded policy) and ``seen`` (the
    training env's observations, given to the model) with the policy's actions; assert the
    actions are equal; return the agent observations seen."""
    obs, _ = raw.reset(seed=seed)
    agent_obs, _ = seen.reset(seed=seed)
    policy.reset()
    start = np.ones(1, dtype=bool)
    seen_obs = []
    for _ in range(steps):
        action, _ = policy.predict(obs[None], episode_start=start)
        start[:] = False
        direct, _ = policy.model.predict(
            policy.normalizer.normalize_obs(agent_obs[None]), deterministic=True
        )
        np.testing.assert_array_equal(action, np.clip(direct, -1, 1))
        seen_obs.append(agent_obs)
        obs, _, term, _, _ = raw.step(action[0])
        agent_obs, _, term2, _, _ = seen.step(action[0])
        assert term == term2
        if term:
            break
    return np.array(seen_obs)


def test_loaded_policy_on_raw_observations_equals_the_model_on_the_training_env(run):
    policy = load_policy(run)
    raw = gym.make("FurutaHold-v0")
    seen = gym.make("FurutaHold-v0", **OPTIONS)
    _plays_like_the_model(policy, raw, seen, seed=21, steps=60)


def test_a_masked_policy_is_blind_to_a_full_disk_turn(run):
    """The issue's offset experiment, on the loaded policy: one turn away, the same actions."""
    policy = load_policy(run)
    thetas = []
    for offset in (0.0, 2 * math.pi):
        env = gym.make("FurutaHold-v0")
        obs, _ = env.reset(seed=2, options={"state": [offset, 0.0, 0.01, 0.0]})
        policy.reset()
        actions = []
        for _ in range(100):
            action, _ = policy.predict(obs)
            actions.append(action)
            obs, _, term, _, _info = env.step(action)
            if term:
                break
        thetas.append(np.array(actions))
    np.testing.assert_array_equal(thetas[0], thetas[1])


def test_episode_start_restarts_the_history_of_its_rows_only(run):
    policy = load_policy(run)
    obs = np.zeros((2, 5), dtype=np.float32)
    policy.predict(obs, episode_start=np.ones(2, dtype=bool))
    moved = obs + np.float32(0.01)
    policy.predict(moved, episode_start=np.array([False, True]))
    seen = policy._agent.obs
    np.testing.assert_array_equal(seen[1, :5], seen[1, 5:10])  # restarted
    assert not np.array_equal(seen[0, :5], seen[0, 5:10])  # continued


def test_best_is_chosen_by_the_protocol_score_not_by_return():
    fell = {"protocol_score": [0.1, 0.1, 5.0, 0.1], "return": 2e3}
    held = {"protocol_score": [0.0, 0.0, 9.0, 0.2], "return": 1e3}
    better = {"protocol_score": [0.0, 0.0, 8.0, 0.3], "return": 1e3}
    assert selection_key(held) < selection_key(fell)
    assert selection_key(better) < selection_key(held)
    assert selection_key({"return": 5e3}) > selection_key(fell)  # no score: last


FILTERED = {"mask_theta1": True, "history": 2, "command_filter": 0.5}


@pytest.fixture(scope="module")
def filtered_run(tmp_path_factory, kit):
    out = tmp_path_factory.mktemp("cmd") / "run"
    # eval_freq: the periodic evaluation plays the filtered command too (its dt from the env)
    return train(
        kit.tiny_config("ppo", out, env_id="FurutaNav-v0", env_kwargs=dict(FILTERED), eval_freq=128)
    )


def test_a_run_with_a_filtered_command_plays_its_training_actions(filtered_run):
    """command_filter is recorded, and load_policy on raw observations acts as the model
    on the training env's observations (which hold the filtered command), presses included."""
    policy = load_policy(filtered_run)
    assert policy.metadata["observation"] == FILTERED
    assert policy.model.observation_space.shape == (13,)
    assert policy.metadata["evaluation"]["episodes"] == 2
    press = {"commands": "pulses", "command_options": {"start": 0.05, "press": 0.3}}
    raw = gym.make("FurutaNav-v0", **press)
    seen = gym.make("FurutaNav-v0", **press, **FILTERED)
    filtered = _plays_like_the_model(policy, raw, seen, seed=4, steps=400)[:, -1]
    assert np.ptp(filtered) > 0.1  # the switch was pressed: the filtered command moved


def test_a_run_without_the_option_records_todays_observation(run):
    """Old runs and runs without command_filter: the same options, so they load and play
    as before (the option is absent, not 0)."""
    policy = load_policy(run)
    assert "command_filter" not in policy.metadata["observation"]
    assert "command_filter" not in policy.observation_options


def test_certify_and_onnx_refuse_a_filtered_command_in_one_line(filtered_run):
    """Neither the certificate's linearization nor the ONNX graph models the filter's
    state: both refuse by name instead of building a wrong loop."""
    from agents.linearize import LayoutError, linearize_policy
    from agents.onnx_export import ExportError, policy_graph

    policy = load_policy(filtered_run)
    with pytest.raises(LayoutError, match="command_filter"):
        linearize_policy(policy, dt=0.01, torque_limit=0.2)
    with pytest.raises(ExportError, match="command_filter"):
        policy_graph(policy)
