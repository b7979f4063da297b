"""experiments.pipeline: training runs as executor jobs, the same runs in any worker, reuse."""

import numpy as np

from experiments.pipeline import plan_runs, train_or_reuse
from experiments.protocol.scenarios import resolve_scenarios
from experiments.run.executors import ProcessExecutor
from experiments.run.rollout import evaluate

SETUP = {
    "algos": ["ppo"],
    "timesteps": {"ppo": 256},
    "env_id": "FurutaHold-v0",
    "env_kwargs": {},
    "retrain": False,
    "quick": False,
    "progress": False,
    "eval_freq": 0,
}


def _episodes(spec):
    return evaluate([spec], resolve_scenarios(["hold"]), 2, keep=[0], progress=False)


def test_runs_trained_in_processes_equal_the_sequential_run_and_are_reused(tmp_path, capsys):
    # One seed here, in this process...
    (alone,), _ = train_or_reuse(**SETUP, seeds=[1], runs_dir=tmp_path / "seq")
    # ...two seeds as jobs of two worker processes.
    with ProcessExecutor(2) as executor:
        (both,), records = train_or_reuse(
            **SETUP, seeds=[0, 1], runs_dir=tmp_path / "par", executor=executor
        )
        assert [r["seed"] for r in records] == [0, 1]
        assert all(r["action"].startswith("trained in") for r in records)
        assert all(r["timesteps"] >= 256 for r in records)
        # Seed 1 is the same network whichever process trained it: the same episodes.
        a, b = _episodes(alone)[0], _episodes(both)[1]
        assert b.source.endswith("seed1") and b.train_seed == 1 == a.train_seed
        for name in a.metrics:
            assert np.array_equal(a.metrics[name], b.metrics[name], equal_nan=True), name
        assert np.array_equal(a.traces[0].torque, b.traces[0].torque)
        # A rerun trains nothing: every finished run is reused.
        capsys.readouterr()
        lines = []
        _, again = train_or_reuse(
            **SETUP, seeds=[0, 1], runs_dir=tmp_path / "par", executor=executor, say=lines.append
        )
    assert [r["action"] for r in again] == ["reuse", "reuse"]
    # The plan goes to the callback, one line per run; the library prints nothing.
    assert sum(": reuse " in line for line in lines) == 2 and len(lines) == 2
    assert capsys.readouterr().out == ""


def test_plan_resumes_an_interrupted_run_and_trains_a_missing_one(tmp_path):
    import json

    train_or_reuse(**SETUP, seeds=[0], runs_dir=tmp_path)
    meta_path = tmp_path / "ppo-FurutaHold-v0-seed0" / "metadata.json"
    meta = json.loads(meta_path.read_text())
    meta["status"] = "interrupted"  # as a killed compare leaves a run
    meta_path.write_text(json.dumps(meta))
    setup = {k: v for k, v in SETUP.items() if k not in ("progress", "eval_freq")}
    plan = plan_runs(**setup, seeds=[0, 1], runs_dir=tmp_path, residuals=[None])
    assert [(p.seed, p.action) for p in plan] == [(0, "resume"), (1, "train")]
    assert [p.name for p in plan] == ["ppo seed 0", "ppo seed 1"]


def test_jobs_alongside_the_training_run_after_it_and_their_results_are_stored(tmp_path):
    """train_or_reuse's ``alongside`` jobs (compare's evaluation shards) run on the executor
    behind the training jobs; each store gets its own job's result, a reused run leaves them
    still run."""
    from experiments.run.executors import Job

    got = []
    alongside = [(Job(f"pow {k}", pow, (k, 2)), got.append) for k in (3, 4)]
    _, records = train_or_reuse(**SETUP, seeds=[0], runs_dir=tmp_path, alongside=alongside)
    assert got == [9, 16] and records[0]["action"].startswith("trained in")
    _, records = train_or_reuse(**SETUP, seeds=[0], runs_dir=tmp_path, alongside=alongside[:1])
    assert got == [9, 16, 9] and records[0]["action"] == "reuse"
