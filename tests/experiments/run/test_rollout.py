import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401
from baselines.observer import DisturbanceObserver
from experiments.protocol.scenarios import MONTECARLO, get_scenario
from experiments.run.policies import make_policy
from experiments.run.rollout import PolicySource, evaluate, parse_policy, run_episodes
from furuta_gym.metrics import METRICS, TraceRecorder, episode_metrics


def single_env_episode(scenario, options, episode, policy_name):
    """A plain gymnasium.make rollout of one episode, as `furuta rollout` does it."""
    env = gym.make(scenario.env_id, **options)
    policy = make_policy(policy_name, env)
    recorder = TraceRecorder.for_env(env)
    observer = DisturbanceObserver.for_env(env)
    obs, info = env.reset(seed=int(scenario.seed + episode))
    recorder.begin(info)
    policy.reset()
    observer.update(obs, 0.0)
    estimates = []
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        recorder.record(info)
        estimates.append(observer.update(obs, info["torque"]))
        if terminated or truncated:
            break
    return episode_metrics(recorder.trace(terminated)), np.array(estimates)


def test_batched_episodes_equal_single_env_rollouts_across_groups():
    # The Monte Carlo scenario steps several vector envs (sensor settings) in lockstep
    # with one batched predict: each episode must still be the plain single-env episode.
    n = 4
    result = run_episodes(
        PolicySource(parse_policy("hinf")).for_env, MONTECARLO, n, keep=[2], estimates=True
    )
    assert result.episode.tolist() == list(range(n))
    assert result.seed.tolist() == [MONTECARLO.seed + i for i in range(n)]
    groups = MONTECARLO.episode_groups(n)
    assert len(groups) > 1
    for options, idx in groups:
        for i in idx:
            expected, estimates = single_env_episode(MONTECARLO, options, int(i), "hinf")
            for name in METRICS:
                np.testing.assert_equal(result.metrics[name][i], expected[name], err_msg=name)
            if i == 2:
                np.testing.assert_allclose(result.estimates[2], estimates, rtol=0, atol=1e-12)
                assert len(result.traces[2]) == len(estimates) == result.steps[2]
    assert set(result.traces) == {2} and result.observations[2].shape == (result.steps[2], 5)


def test_each_sub_env_plays_one_episode_to_its_first_end():
    zero = PolicySource(parse_policy("zero"))
    result = run_episodes(zero.for_env, get_scenario("hold"), 3, keep=[0])
    assert result.metrics["fell"].tolist() == [1.0, 1.0, 1.0]
    assert np.all(result.steps < 1000) and len(result.traces[0]) == result.steps[0]
    assert abs(np.degrees(result.traces[0].state[-1, 2])) > 20.0  # the step that fell
    held = run_episodes(PolicySource(parse_policy("lqr")).for_env, get_scenario("hold"), 2)
    assert held.steps.tolist() == [1000, 1000] and held.metrics["fell"].tolist() == [0.0, 0.0]
    with pytest.raises(ValueError, match="keep"):
        run_episodes(zero.for_env, get_scenario("hold"), 2, keep=[5])


def test_evaluate_plays_scenarios_with_equal_episodes_once(monkeypatch):
    import experiments.run.rollout as ev

    calls = []
    real = ev.run_lockstep

    def counting(*args, **kwargs):
        calls.append([s.name for s in args[1]])
        return real(*args, **kwargs)

    monkeypatch.setattr(ev, "run_lockstep", counting)
    scenarios = [get_scenario("hold"), dataclasses.replace(get_scenario("hold"), name="hold-copy")]
    sets = evaluate([parse_policy("zero"), parse_policy("lqr")], scenarios, 2, progress=False)
    assert calls == [["hold"], ["hold"]]  # once per policy
    assert [(s.policy, s.scenario) for s in sets] == [
        ("zero", "hold"),
        ("zero", "hold-copy"),
        ("lqr", "hold"),
        ("lqr", "hold-copy"),
    ]
    np.testing.assert_array_equal(sets[0].steps, sets[1].steps)
    # A family's levels run together, in one lockstep call per policy; its nominal level
    # plays the operator episodes (shared with operator at the same episode count).
    calls.clear()
    family = [get_scenario(n) for n in ("operator", "w0@-100%", "w0@0%", "w0@+200%")]
    sets = evaluate([parse_policy("zero")], family, 1, progress=False)
    assert calls == [["operator"], ["w0@-100%", "w0@+200%"]]
    assert [s.scenario for s in sets] == [f.name for f in family]


def test_parse_policy():
    assert parse_policy("hinf").kind == "baseline"
    with pytest.raises(ValueError, match="unknown policy 'nope'"):
        parse_policy("nope")
    with pytest.raises(ValueError, match="empty"):
        parse_policy(" ")
    with pytest.raises(ValueError, match="no run directory"):
        parse_policy("label=")


def test_family_levels_in_lockstep_equal_their_separate_runs():
    from experiments.run.rollout import run_lockstep

    scenarios = [get_scenario(n) for n in ("m_w@-50%", "m_w@+150%", "delay@40ms")]
    source = PolicySource(parse_policy("hinf"))
    together = run_lockstep(source.for_env, scenarios, 3, keep=[1], estimates=True)
    for s, a in zip(scenarios, together, strict=True):
        b = run_episodes(source.for_env, s, 3, keep=[1], estimates=True)
        assert a.scenario == s.name and a.seed.tolist() == b.seed.tolist()
        np.testing.assert_array_equal(a.steps, b.steps)
        for name in METRICS:
            np.testing.assert_array_equal(a.metrics[name], b.metrics[name], err_msg=name)
        np.testing.assert_array_equal(a.traces[1].state, b.traces[1].state)
        np.testing.assert_array_equal(a.estimates[1], b.estimates[1])
    with pytest.raises(ValueError, match="env id"):
        run_lockstep(source.for_env, [get_scenario("hold"), get_scenario("operator")], 1)


def test_lockstep_closes_its_envs_when_predict_raises(monkeypatch):
    # Every vector env run_lockstep made is closed, although the policy failed mid-episode.
    from experiments.run.rollout import run_lockstep
    from furuta_gym.vector import FurutaVectorEnv

    made, closed = [], []
    real_init, real_close = FurutaVectorEnv.__init__, FurutaVectorEnv.close

    def init(self, *args, **kwargs):
        real_init(self, *args, **kwargs)
        made.append(id(self))

    def close(self, *args, **kwargs):
        closed.append(id(self))
        return real_close(self, *args, **kwargs)

    monkeypatch.setattr(FurutaVectorEnv, "__init__", init)
    monkeypatch.setattr(FurutaVectorEnv, "close", close)

    class Failing:
        calls = 0

        def reset(self):
            pass

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            Failing.calls += 1
            if Failing.calls == 3:
                raise RuntimeError("the policy failed")
            return np.zeros((len(obs), 1), dtype=np.float32), state

    scenarios = [get_scenario(n) for n in ("m_w@-50%", "m_w@+150%")]
    with pytest.raises(RuntimeError, match="the policy failed"):
        run_lockstep(lambda env: Failing(), scenarios, 2)
    assert len(made) >= 2 and sorted(closed) == sorted(made)


def test_each_policy_plays_the_scenarios_of_its_task(tmp_path):
    """A holding controller never plays a swing-up scenario (and the swing-up policies only
    those): their observations differ, and a holding loop never swings up."""
    from experiments.run.rollout import PolicySpec, plays, policy_task, unplayed

    hold, swing = get_scenario("hold"), get_scenario("swingup")
    run = tmp_path / "run"
    run.mkdir()
    (run / "metadata.json").write_text('{"env_id": "FurutaSwingUp-v0"}')
    hinf, swingup = parse_policy("hinf"), parse_policy("swingup")
    agent = PolicySpec("agent", "agent", (str(run),))
    custom = PolicySpec.custom("mine", make_policy("zero", gym.make("FurutaHold-v0")))
    assert [policy_task(s) for s in (hinf, swingup, agent, custom)] == [
        "hold",
        "swingup",
        "swingup",
        None,
    ]
    assert plays(hinf, hold) and not plays(hinf, swing)
    assert plays(swingup, swing) and not plays(swingup, hold) and not plays(agent, hold)
    assert plays(custom, hold) and plays(custom, swing)
    hold_run = tmp_path / "hold-run"
    hold_run.mkdir()
    (hold_run / "metadata.json").write_text('{"env_id": "FurutaHold-v0"}')
    with pytest.raises(ValueError, match="pools runs of different tasks"):
        parse_policy(f"mixed={run},{hold_run}")
    unreadable = tmp_path / "broken"
    unreadable.mkdir()  # no metadata: for any task, so loading it says what is wrong
    assert policy_task(PolicySpec("b", "agent", (str(unreadable),))) is None
    assert unplayed([hinf, swingup, custom], [hold, swing]) == {
        "hinf": ["swingup"],
        "swingup": ["hold"],
    }
    sets = evaluate([hinf, swingup], [hold, swing], 2, progress=False)
    assert [(s.policy, s.scenario) for s in sets] == [("hinf", "hold"), ("swingup", "swingup")]
    assert sets[1].metrics["swung_up"].tolist() == [1.0, 1.0]


def test_training_mismatches_name_shipped_agents_without_a_machine_path():
    """An agent played off its training set-up is listed for the report by a portable path
    (``agents/pretrained/...``), never the machine's absolute one."""
    from agents.pretrained import shipped
    from experiments.run.rollout import PolicySpec, training_mismatches

    seeds = shipped()["ppo-residual-swingup"]
    spec = PolicySpec("ppo-residual-swingup", "agent", tuple(str(p.resolve()) for p in seeds))
    lines = training_mismatches([spec], [get_scenario("swingup_torque@0.1Nm")])
    assert len(lines) == len(seeds)
    for line, path in zip(lines, seeds, strict=True):
        assert line.startswith(f"agents/pretrained/{path.name} on swingup_torque@0.1Nm: ")
        assert "torque limit 0.2 N·m, evaluated at 0.1" in line
