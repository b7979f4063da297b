"""The small evaluation the executor tests run everywhere (in-process, processes, Ray)."""


def policies_and_scenarios():
    """(specs, scenarios, episodes): two baselines and one seed of a shipped agent on two
    scenarios and a two-level family, a few episodes each."""
    from experiments.evaluate import PolicySpec, parse_policy
    from experiments.scenarios import resolve_scenarios

    ppo = parse_policy("ppo")
    specs = [parse_policy("hinf"), parse_policy("lqr"), PolicySpec("ppo", "agent", ppo.sources[:1])]
    scenarios = resolve_scenarios(["hold", "pulses", "m_w@+20%", "m_w@-20%"])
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
