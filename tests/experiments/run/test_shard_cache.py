"""experiments.run.shard_cache: finished shards kept on disk and loaded bit for bit, never stale."""

import shutil

import pytest
from executor_case import assert_same_episodes  # tests/experiments (conftest.py)

import experiments.run.rollout as evaluate_module
from experiments.protocol.scenarios import resolve_scenarios
from experiments.run.rollout import PolicySpec, evaluate, parse_policy, plan_shards
from experiments.run.shard_cache import ShardCache


@pytest.fixture
def case(tmp_path):
    run = tmp_path / "ppo-run"  # a copy: the test changes a file of it
    shutil.copytree(parse_policy("ppo-residual-lqr").sources[0], run)
    specs = [parse_policy("hinf"), PolicySpec("ppo", "agent", (str(run),))]
    scenarios = resolve_scenarios(["hold", "m_w@+20%", "m_w@-20%"])
    return specs, scenarios, run


def _counting(monkeypatch):
    played = []
    real = evaluate_module.run_shard

    def run_shard(shard):
        played.append(shard.name)
        return real(shard)

    monkeypatch.setattr(evaluate_module, "run_shard", run_shard)
    return played


def test_a_rerun_loads_the_finished_shards_and_plays_the_rest(case, tmp_path, monkeypatch):
    _, scenarios, _ = case
    specs = [parse_policy("hinf"), parse_policy("zero")]
    cache = ShardCache(tmp_path / "shards")
    kw = {"keep": [0], "estimates": True, "progress": False}
    first = evaluate(specs, scenarios, 2, cache=cache, **kw)
    files = sorted(cache.directory.glob("*.npz"))
    assert len(files) == len(plan_shards(specs, scenarios, 2)[0]) == 4
    files[0].unlink()  # as if the run had been killed before that shard finished
    played = _counting(monkeypatch)
    again = evaluate(specs, scenarios, 2, cache=cache, **kw)
    assert len(played) == 1
    assert_same_episodes(first, again)  # traces, estimates and observations included
    assert first[0].estimates and first[0].observations
    played.clear()
    assert_same_episodes(first, evaluate(specs, scenarios, 2, cache=cache, **kw))
    assert played == []
    cache.clear()
    assert not cache.directory.exists()


def test_the_key_follows_the_policy_files_and_the_scenarios(case, tmp_path):
    specs, scenarios, run = case
    cache = ShardCache(tmp_path)
    shards, _ = plan_shards(specs, scenarios, 2)
    agent = next(s for s in shards if s.spec.kind == "agent")
    before = cache.key(agent)
    meta = run / "metadata.json"
    meta.write_bytes(meta.read_bytes() + b" ")
    assert cache.key(agent) != before
    (other,), _ = plan_shards(specs[:1], scenarios[:1], 3)
    (same,), _ = plan_shards(specs[:1], scenarios[:1], 2)
    assert cache.key(other) != cache.key(same) == cache.key(shards[0])

    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return obs[:, :1] * 0, state

    custom = PolicySpec.custom("mine", Zero())
    (mine,), _ = plan_shards([custom], scenarios[:1], 1)
    assert cache.key(mine) is None


def test_the_key_follows_the_code_that_plays_the_episodes(case, tmp_path, monkeypatch):
    # An edited baseline (or env, or the design table) never meets the shards of the code
    # before it: the key holds a digest of furuta_gym's, baselines' and agents' sources.
    import experiments.run.shard_cache as shard_cache

    specs, scenarios, _ = case
    cache = ShardCache(tmp_path)
    (shard,), _ = plan_shards(specs[:1], scenarios[:1], 2)
    digest = shard_cache.code_digest()
    assert len(digest) == 64 and shard_cache.code_digest() is digest  # computed once
    before = cache.key(shard)
    monkeypatch.setattr(shard_cache, "code_digest", lambda: "0" * 64)
    assert cache.key(shard) != before


def test_a_killed_saves_temporary_file_is_removed_and_nothing_else(tmp_path):
    import subprocess
    import sys

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    orphan = tmp_path / f".0123abcd.npz.furuta-{dead.pid}-0123456789ab.tmp"
    orphan.write_bytes(b"half")
    (tmp_path / ".mine.tmp").write_bytes(b"user")
    ShardCache(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".mine.tmp"]
