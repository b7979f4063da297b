"""Run by test_executors.py in a loopback-only network namespace (benchmarks.loopback).

Starts a local Ray head with 2 CPUs, evaluates the policies of the test on Ray
twice -- once untouched, once while a watcher kills (SIGKILL) the first worker
process it finds running a job -- then runs a tiny ``furuta tune --ray local``
study on the same cluster, and pickles both results, the killed pid, the
study's trials and the cluster's addresses to the file named by argv[1].
"""

import os
import pickle
import signal
import socket
import sys
import threading
import time
from pathlib import Path


def find_job_worker(deadline: float) -> int | None:
    """The pid of a Ray worker running a job (its process title is ray::_run_job)."""
    while time.monotonic() < deadline:
        for name in os.listdir("/proc"):
            if not name.isdigit():
                continue
            try:
                with open(f"/proc/{name}/cmdline", "rb") as f:
                    if f.read().startswith(b"ray::_run_job"):
                        return int(name)
            except OSError:
                continue
        time.sleep(0.005)
    return None


def main() -> None:
    from executor_case import policies_and_scenarios

    from experiments.run.executors import RayExecutor
    from experiments.run.rollout import evaluate

    out = sys.argv[1]
    root = Path(out).parent
    specs, scenarios, episodes = policies_and_scenarios()
    killed: list[int] = []

    def killer() -> None:
        pid = find_job_worker(time.monotonic() + 60)
        if pid is not None:
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    with RayExecutor("local", workers=2, max_retries=3) as executor:
        import ray

        nodes = [n["NodeManagerAddress"] for n in ray.nodes()]
        plain = evaluate(specs, scenarios, episodes, keep=[0], progress=False, executor=executor)
        watcher = threading.Thread(target=killer, daemon=True)
        watcher.start()
        hit = evaluate(specs, scenarios, episodes, keep=[0], progress=False, executor=executor)
        watcher.join(timeout=5)
        cpus = executor.workers
        import math

        from experiments.run.executors import Job, JobFailed

        try:
            executor.run([Job("fine", math.sqrt, (1.0,)), Job("negative root", math.sqrt, (-1.0,))])
            failed = None
        except JobFailed as exc:
            failed = (exc.job, exc.error)
        # furuta tune --ray local joins the running Ray: its workers are Ray tasks.
        from executor_case import tune_arguments

        from experiments.cli import main as furuta

        tune_status = furuta([*tune_arguments(root), "--trials", "3", "--ray", "local"])
    import optuna

    storage = optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(root / "study.journal"))
    )
    study = optuna.load_study(study_name="ppo-FurutaHold-v0", storage=storage)
    trials = [(t.number, t.state.name, t.user_attrs.get("worker")) for t in study.get_trials()]
    interfaces = sorted(n for _, n in socket.if_nameindex())
    with open(out, "wb") as f:
        pickle.dump(
            {
                "plain": plain,
                "killed_run": hit,
                "killed": killed,
                "nodes": nodes,
                "cpus": cpus,
                "interfaces": interfaces,
                "tune_status": tune_status,
                "failed": failed,
                "trials": trials,
                "driver": os.getpid(),
            },
            f,
        )


if __name__ == "__main__":
    main()
