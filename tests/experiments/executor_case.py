"""Shared helpers of tests/experiments: the small evaluation the executor tests run everywhere
(in-process, processes, Ray), and a few more."""

import numpy as np


def policies_and_scenarios():
    """(specs, scenarios, episodes): two baselines and one seed of a shipped agent on hold
    and a two-level family (stepped in lockstep), two episodes each."""
    from experiments.protocol.scenarios import resolve_scenarios
    from experiments.run.rollout import PolicySpec, parse_policy

    ppo = parse_policy("ppo-residual-lqr")
    specs = [parse_policy("hinf"), parse_policy("lqr"), PolicySpec("ppo", "agent", ppo.sources[:1])]
    scenarios = resolve_scenarios(["hold", "m_w@+20%", "m_w@-20%"])
    return specs, scenarios, 2


def tune_arguments(root):
    """``furuta tune`` arguments for a tiny study in ``root`` (PPO, 128 steps a trial)."""
    import yaml

    entry = {
        "n_timesteps": 640,
        "policy": "MlpPolicy",
        "n_envs": 2,
        "normalize": "dict(norm_obs=True, norm_reward=True)",
        "n_steps": 64,
        "batch_size": 64,
    }
    base = root / "base.yml"
    base.write_text(yaml.safe_dump({"FurutaHold-v0": entry}))
    return [
        "tune",
        "--algo",
        "ppo",
        "--timesteps",
        "128",
        "--evaluations",
        "2",
        "--validation-episodes",
        "1",
        "--hyperparams",
        str(base),
        "--storage",
        str(root / "study.journal"),
        "--out",
        str(root / "best.yml"),
        "--startup-trials",
        "1",
        "--no-progress-bar",
    ]


def assert_same_episodes(a, b):
    """Two evaluate() results hold the same episodes, bit for bit."""
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert (x.scenario, x.policy, x.source, x.train_seed) == (
            y.scenario,
            y.policy,
            y.source,
            y.train_seed,
        )
        assert np.array_equal(x.episode, y.episode)
        assert np.array_equal(x.seed, y.seed)
        assert np.array_equal(x.steps, y.steps)
        assert x.metrics.keys() == y.metrics.keys()
        for name in x.metrics:
            assert np.array_equal(x.metrics[name], y.metrics[name], equal_nan=True), name
        assert x.traces.keys() == y.traces.keys()
        for i in x.traces:
            _same_trace(x.traces[i], y.traces[i])
        for field in ("estimates", "observations"):
            ex, ey = getattr(x, field), getattr(y, field)
            assert ex.keys() == ey.keys(), field
            for i in ex:
                assert np.array_equal(ex[i], ey[i]), field


def _same_trace(a, b):
    import dataclasses

    for f in dataclasses.fields(a):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and np.array_equal(va, vb, equal_nan=True), f.name
        else:
            assert va == vb, f.name


def slow_big_result(seconds):
    """A job that sleeps, then returns 4 MB: more than a pipe holds, so its worker blocks
    sending it until the parent reads it (the orphaned-worker test)."""
    import time

    time.sleep(seconds)
    return b"x" * (4 << 20)


def special_output(directory, name, kind):
    """``directory/name`` made a FIFO or a symlink to ``directory/real.png`` (which holds
    b"user"), for the tests of outputs that must be refused, not replaced; returns both."""
    import os

    path, real = directory / name, directory / "real.png"
    real.write_bytes(b"user")
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to(real)
    return path, real
