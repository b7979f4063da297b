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
