"""The executors: one interface, the same episodes whichever runs them, faults named or survived.

The Ray test starts a real local Ray (a head node with 2 CPUs) in a subprocess
inside a loopback-only network namespace (benchmarks.loopback), bounded in
time and killed in a finalizer; it skips, saying why, only where no such
namespace can be made.
"""

import math
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from executor_case import assert_same_episodes, policies_and_scenarios  # tests/experiments

from experiments.protocol.scenarios import resolve_scenarios
from experiments.run.executors import (
    Job,
    JobFailed,
    ProcessExecutor,
    SequentialExecutor,
    _InOrder,
    make_executor,
)
from experiments.run.rollout import PolicySpec, evaluate, parse_policy

HERE = Path(__file__).resolve().parent.parent  # tests/experiments: the shared helpers

#: seconds the Ray subprocess may take (it needs about 20 on 2 busy cores)
RAY_TIMEOUT = 240


@pytest.fixture(scope="module")
def case():
    return policies_and_scenarios()


@pytest.fixture(scope="module")
def processes():
    """Two spawned workers, shared by the tests of this module (they start once)."""
    with ProcessExecutor(2) as executor:
        yield executor


@pytest.fixture(scope="module")
def sequential(case):
    specs, scenarios, episodes = case
    return evaluate(specs, scenarios, episodes, keep=[0], progress=False)


def test_in_order_releases_results_in_job_order_once():
    order = _InOrder(3)
    assert list(order.add(2, "c")) == []
    assert list(order.add(0, "a")) == ["a"]
    assert list(order.add(0, "again")) == []  # a job that finished twice counts once
    assert list(order.add(1, "b")) == ["b", "c"]


def test_sequential_is_the_default_executor(sequential, case):
    _, scenarios, _ = case
    assert [s.scenario for s in sequential[:3]] == [s.name for s in scenarios]
    assert [s.policy for s in sequential[::3]] == ["hinf", "lqr", "ppo"]
    assert isinstance(make_executor(), SequentialExecutor)
    assert isinstance(make_executor(jobs=1), SequentialExecutor)
    assert make_executor(jobs=0).workers == os.cpu_count()


def test_processes_give_the_sequential_episodes_bit_for_bit(sequential, case, processes):
    specs, scenarios, episodes = case
    parallel = evaluate(specs, scenarios, episodes, keep=[0], progress=False, executor=processes)
    assert_same_episodes(sequential, parallel)
    results = processes.run([Job(f"sqrt {x}", math.sqrt, (x,)) for x in (4.0, 9.0, 16.0)])
    assert results == [2.0, 3.0, 4.0]


@pytest.mark.parametrize("kind", ["sequential", "processes"])
def test_a_failing_job_names_itself_and_the_error(kind, processes):
    ghost = PolicySpec("ghost", "agent", ("/nonexistent/run-dir",))
    scenarios = resolve_scenarios(["hold"])
    executor = SequentialExecutor() if kind == "sequential" else processes
    with pytest.raises(JobFailed) as info:
        evaluate([parse_policy("zero"), ghost], scenarios, 1, progress=False, executor=executor)
    assert info.value.job == "ghost[0] / hold"
    assert "ghost[0] / hold" in str(info.value)
    assert "/nonexistent/run-dir" in info.value.error


def test_process_job_error_carries_the_worker_exception_type(processes):
    with pytest.raises(JobFailed) as info:
        processes.run([Job("fine", math.sqrt, (1.0,)), Job("negative root", math.sqrt, (-1.0,))])
    assert info.value.job == "negative root"
    assert info.value.error.startswith("ValueError: ")
    assert processes.run([Job("after a failure", math.sqrt, (4.0,))]) == [2.0]


ORPHAN_PARENT = """
import os, sys, time
sys.path.insert(0, sys.argv[2])
from experiments.run.executors import Job, ProcessExecutor
from executor_case import slow_big_result
executor = ProcessExecutor(2, context=sys.argv[1])
pool = executor._ensure_pool()
futures = [pool.submit(slow_big_result, 1.0) for _ in range(4)]
while len(pool._processes) < 2:
    time.sleep(0.05)
print(" ".join(str(pid) for pid in pool._processes), flush=True)
time.sleep(600)
"""


def _gone(pid):
    """No such process, or a zombie (exited, waiting to be reaped by whoever adopted it)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("context", ["spawn", "forkserver"])
def test_workers_of_a_sigkilled_parent_exit_within_seconds(context):
    import time

    parent = subprocess.Popen(
        [sys.executable, "-c", ORPHAN_PARENT, context, str(HERE)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    workers = []
    try:
        workers = [int(pid) for pid in parent.stdout.readline().split()]
        assert len(workers) == 2
        time.sleep(1.5)  # the jobs are done: the workers are sending 4 MB to the parent
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not all(_gone(pid) for pid in workers):
            time.sleep(0.1)
        assert all(_gone(pid) for pid in workers), f"orphaned workers {workers} still run"
    finally:
        parent.kill()
        parent.wait()
        for pid in workers:
            if not _gone(pid):
                os.kill(pid, signal.SIGKILL)  # only the workers this test started


def test_cli_evaluate_jobs_writes_the_sequential_files(tmp_path):
    from experiments.cli import main

    common = ["evaluate", "--policy", "hinf", "--policy", "zero", "--scenario", "hold"]
    common += ["--scenario", "pulses", "--episodes", "2", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "seq")]) == 0
    assert main([*common, "--out", str(tmp_path / "par"), "--jobs", "2"]) == 0
    for name in ("episodes.csv", "results.csv"):
        assert (tmp_path / "seq" / name).read_bytes() == (tmp_path / "par" / name).read_bytes()


def test_cli_rejects_bad_executor_options(tmp_path, capsys, monkeypatch):
    from experiments.cli import main

    base = ["evaluate", "--policy", "zero", "--scenario", "hold", "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as info:
        main([*base, "--jobs", "-2"])
    assert info.value.code == 2
    assert "--jobs must be at least 1" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    with pytest.raises(SystemExit) as info:
        main([*base, "--ray", "local"])
    assert info.value.code == 2
    assert "furuta-gym[distributed]" in capsys.readouterr().err


# --------------------------------------------------------------------------- Ray
@pytest.fixture(scope="module")
def ray_run(tmp_path_factory):
    """Run ray_kill_worker.py in a loopback-only namespace; its pickled results.

    The subprocess (and the Ray head, raylet and workers it starts, all in its
    process group) is bounded by RAY_TIMEOUT and killed at the end whatever
    happened.
    """
    from benchmarks.loopback import unavailable, wrap

    pytest.importorskip("ray", reason="Ray is the extra furuta-gym[distributed] (make test has it)")
    reason = unavailable()
    if reason is not None:
        pytest.skip(f"Ray runs on loopback alone here, and {reason}")
    out = tmp_path_factory.mktemp("ray") / "result.pkl"
    env = dict(
        os.environ,
        RAY_USAGE_STATS_ENABLED="0",
        PYTHONPATH=os.pathsep.join(p for p in (str(HERE), os.environ.get("PYTHONPATH")) if p),
    )
    proc = subprocess.Popen(
        wrap([sys.executable, str(HERE / "ray_kill_worker.py"), str(out)]),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        log, _ = proc.communicate(timeout=RAY_TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        log, _ = proc.communicate()
        pytest.fail(f"the Ray run took more than {RAY_TIMEOUT} s:\n{log.decode()[-3000:]}")
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever Ray left behind in the group
        except ProcessLookupError:
            pass
    assert proc.returncode == 0, log.decode()[-3000:]
    with open(out, "rb") as f:
        return pickle.load(f)


def test_ray_runs_on_loopback_alone(ray_run):
    assert ray_run["interfaces"] == ["lo"]
    assert ray_run["nodes"] == ["127.0.0.1"]
    assert ray_run["cpus"] == 2


def test_a_failing_ray_job_names_itself_and_the_error(ray_run):
    job, error = ray_run["failed"]
    assert job == "negative root" and error.startswith("ValueError: math domain error")


def test_ray_local_gives_the_sequential_episodes(ray_run, sequential):
    assert_same_episodes(sequential, ray_run["plain"])


def test_a_killed_ray_worker_loses_nothing_and_counts_nothing_twice(ray_run, sequential):
    assert len(ray_run["killed"]) == 1  # a worker was killed while it ran a job
    assert_same_episodes(sequential, ray_run["killed_run"])


def test_tune_on_ray_runs_the_trials_in_ray_workers_once_each(ray_run):
    assert ray_run["tune_status"] == 0
    ran = [(n, state, w) for n, state, w in ray_run["trials"] if w is not None]
    assert len(ran) == 3 and all(state in ("COMPLETE", "PRUNED") for _, state, _ in ran)
    assert len({n for n, _, _ in ran}) == 3  # no trial ran twice
    pids = {w["pid"] for _, _, w in ran}
    assert ray_run["driver"] not in pids and len(pids) <= 2  # in the two Ray workers
