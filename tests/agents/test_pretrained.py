"""The shipped pretrained agents: the registry, shipping, and that each one holds (or, a
swing-up agent, swings up)."""

import json

import pytest

from agents.errors import RunError
from agents.pretrained import SAFE_FILES, describe, ship, shipped


def _snapshot(path, seed, safe=True):
    path.mkdir(parents=True)
    meta = {
        "algorithm": "ppo",
        "env_id": "FurutaNav-v0",
        "seed": seed,
        "timesteps_done": 1000,
        "wall_time_s": 60.0,
        "observation": {"mask_theta1": True, "history": 3},
        "residual": None,
    }
    (path / "metadata.json").write_text(json.dumps(meta))
    (path / "model.zip").write_bytes(b"pickle")
    if safe:
        (path / "policy.json").write_text("{}")
        (path / "policy.pt").write_bytes(b"weights")
    (path.parent / "evaluations.json").write_text("[]")
    return path


def test_ship_copies_the_safe_files_only_and_the_registry_finds_them(tmp_path):
    snaps = [_snapshot(tmp_path / f"run{s}" / "best", s) for s in (2, 0)]
    target = tmp_path / "pretrained"
    made = ship("ppo", snaps, target)
    assert [p.name for p in made] == ["ppo-seed2", "ppo-seed0"]
    found = shipped(target)
    assert list(found) == ["ppo"] and [p.name for p in found["ppo"]] == ["ppo-seed0", "ppo-seed2"]
    for p in made:
        assert sorted(f.name for f in p.iterdir()) == sorted([*SAFE_FILES, "evaluations.json"])
    text = describe(found["ppo"])
    assert "ppo on FurutaNav-v0, 2 seeds" in text and "history 3" in text and "θ1 masked" in text


def test_ship_refuses_pickle_only_snapshots_and_bad_names(tmp_path):
    snap = _snapshot(tmp_path / "run" / "best", 0, safe=False)
    with pytest.raises(RunError, match="export-policy"):
        ship("ppo", [snap], tmp_path / "pretrained")
    with pytest.raises(ValueError, match="bad shipped agent name"):
        ship("PPO seed", [snap], tmp_path / "pretrained")
    twice = [_snapshot(tmp_path / f"r{k}" / "best", 1) for k in range(2)]
    with pytest.raises(RunError, match="two snapshots of seed 1"):
        ship("sac", twice, tmp_path / "pretrained")


def test_incomplete_directories_are_not_agents(tmp_path):
    (tmp_path / "ppo-seed0").mkdir()
    (tmp_path / "notes").mkdir()
    assert shipped(tmp_path) == {}
    assert shipped(tmp_path / "missing") == {}


SHIPPED = shipped()


def test_the_recipes_ship():
    """Every shipped agent is the seeds of one command (the cut-short plain ppo snapshots were
    removed: tests/experiments/cli/test_reproduce_agent.py checks the commands): issue 24's
    agents five seeds (0-4), every one of which passes its gate; the earlier two three."""
    assert sorted(SHIPPED) == [
        "ppo-residual-lqg-track",
        "ppo-residual-lqr",
        "ppo-residual-swingup",
        "ppo-residual-swingup3",
    ]
    for name, paths in SHIPPED.items():
        seeds = 5 if name in ("ppo-residual-lqg-track", "ppo-residual-swingup3") else 3
        assert [p.name for p in paths] == [f"{name}-seed{k}" for k in range(seeds)]


@pytest.mark.parametrize(
    "path", [p for paths in SHIPPED.values() for p in paths], ids=lambda p: p.name
)
def test_each_shipped_agent_loads_safely_and_holds_the_nominal_plant(path):
    """No pickle in the package; each seed holds FurutaHold-v0 on fixed episodes."""
    import torch

    from agents import load_policy
    from agents.evaluation import evaluate

    torch.set_num_threads(1)
    assert not any(path.glob("*.pkl")) and not any(path.glob("*.zip"))
    policy = load_policy(path)
    meta = policy.metadata
    for key in ("hyperparams", "timesteps_done", "wall_time_s", "seed", "provenance"):
        assert meta.get(key) is not None, key
    if meta["env_id"] == "FurutaSwingUp-v0":  # a swing-up agent swings up the nominal plant
        from baselines.swingup import SwingUpV1Controller

        # ppo-residual-swingup: on issue 16's base, kept as swingup-v1 (the new swingup is
        # another policy); ppo-residual-swingup3: on issue 23's swingup, told its limit
        assert meta["residual"] in ("swingup-v1", "swingup")
        if meta["residual"] == "swingup-v1":
            assert type(policy.residual) is SwingUpV1Controller
        episodes = evaluate(policy, "FurutaSwingUp-v0", n_episodes=4, seed=1000)
        assert all(e["swung_up"] == 1 for e in episodes)
        return
    episodes = evaluate(policy, "FurutaHold-v0", n_episodes=4, seed=1000)
    assert all(e["fell"] == 0 for e in episodes)
    assert max(e["max_theta2"] for e in episodes) < 3.0  # degrees, from tilts up to 2.9°
