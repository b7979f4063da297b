"""Where the jobs of a command run: here one after the other, in local processes, or on Ray.

A :class:`Job` is a picklable call: a module-level function, its arguments
and a name. Everything a job's result depends on (its seeds above all) is in
its arguments, never in the worker that runs it, so every executor and every
number of workers gives the same results (tested in
tests/experiments/run/test_executors.py). An :class:`Executor` runs a list of
jobs and yields their results in job order, with one progress bar over all
of them; a job that raises makes the executor raise :class:`JobFailed`,
which names the job and the worker's error.

Three executors:

* :class:`SequentialExecutor` -- in this process, in order (the default);
* :class:`ProcessExecutor` -- ``--jobs N`` local processes
  (:class:`concurrent.futures.ProcessPoolExecutor`, spawned, so no state of
  this process leaks into a worker). A worker whose parent dies (even by
  SIGKILL) exits within about a second (:func:`_watch_parent`: a
  parent-death signal on Linux, and a thread polling the parent's pid),
  instead of waiting forever to send a result nobody reads;
* :class:`RayExecutor` -- ``--ray ADDRESS``: ``local`` starts an embedded
  single-node Ray on this machine, ``auto`` or ``HOST:PORT`` joins a running
  cluster (every node needs furuta-gym installed). A worker killed mid-job is
  retried (``max_retries``): its job runs again from its arguments, and the
  executor keeps one result per job, so nothing is lost or counted twice.
  Ray is the optional extra ``furuta-gym[distributed]``, imported only here.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from experiments.errors import JobFailed, UsageError

__all__ = [
    "Executor",
    "Job",
    "JobFailed",
    "ProcessExecutor",
    "RayExecutor",
    "SequentialExecutor",
    "add_executor_arguments",
    "executor_from_args",
    "make_executor",
]


@dataclass(frozen=True)
class Job:
    """One unit of work: ``fn(*args, **kwargs)``, named ``name`` in bars and errors.

    ``fn`` must be a module-level function and the arguments picklable (the
    process and Ray executors send them to another interpreter). The job
    carries its own seeds in its arguments.
    """

    name: str
    fn: Callable[..., Any]
    args: tuple[Any, ...] = ()
    kwargs: dict[str, Any] = field(default_factory=dict)

    def __call__(self) -> Any:
        return self.fn(*self.args, **self.kwargs)


def _error_text(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


#: How often a process worker checks that its parent is alive, s.
PARENT_POLL_S = 0.5


def _process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, dead but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover (another user's pid: it exists)
        return True
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except (OSError, IndexError):  # no /proc (not Linux): os.kill's answer
        return True


def _watch_parent(executor: int, spawned: bool) -> None:
    """Worker initializer: exit when the executor's process ``executor`` is gone.

    A ``spawn`` worker is the executor's child: on Linux the kernel sends it SIGKILL
    at the parent's death (``prctl(PR_SET_PDEATHSIG)``). Everywhere (and for a
    ``forkserver`` worker, whose parent is the fork server, which may outlive the
    executor), a daemon thread checks every :data:`PARENT_POLL_S` s that the parent
    is the same and the executor's process runs, and ends the worker with
    ``os._exit`` once not. Either way a worker blocked writing a result to a dead
    executor's queue does not live on.
    """
    import sys
    import threading
    import time

    if spawned and sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover (no prctl: the thread suffices)
            pass
    ppid = os.getppid()
    if spawned and ppid != executor:  # died before the signal was armed
        os._exit(1)

    def poll() -> None:
        while os.getppid() == ppid and _process_alive(executor):
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=poll, name="furuta-parent-watch", daemon=True).start()


def _run_job(job: Job) -> Any:
    """What a worker runs (module level, so that a spawned process can import it)."""
    from furuta_gym.determinism import apply

    apply()  # the parent's pins are inherited; this checks them before the job uses torch
    return job()


class Executor:
    """Runs jobs and yields their results in job order, with one progress bar.

    Subclasses implement :meth:`_results`; use an executor as a context manager
    (or call :meth:`close`) to release its workers.

    Attributes
    ----------
    name : str
        ``sequential``, ``processes`` or ``ray``.
    workers : int
        How many jobs run at once (Ray: the cluster's CPUs when joined).
    """

    name = "executor"
    workers = 1

    def map(
        self, jobs: Sequence[Job], *, desc: str = "jobs", progress: bool = True
    ) -> Iterator[Any]:
        """Run ``jobs``; yield each one's result, in the order of ``jobs``.

        Raises
        ------
        JobFailed
            The first job (in completion order) that raised; the jobs not yet
            started are cancelled.
        """
        from tqdm.auto import tqdm

        jobs = list(jobs)
        bar = tqdm(total=len(jobs), desc=desc, unit="job", disable=not progress)
        try:
            yield from self._results(jobs, bar)
        finally:
            bar.close()

    def run(self, jobs: Sequence[Job], *, desc: str = "jobs", progress: bool = True) -> list[Any]:
        """:meth:`map` as a list."""
        return list(self.map(jobs, desc=desc, progress=progress))

    def _results(self, jobs: list[Job], bar: Any) -> Iterator[Any]:  # pragma: no cover
        raise NotImplementedError

    def close(self, *, kill: bool = False) -> None:
        """Release the workers (idempotent); ``kill``: stop running jobs at once."""

    def describe(self) -> str:
        """The executor and its worker count, for progress lines."""
        return f"{self.name} ({self.workers} worker{'s' if self.workers != 1 else ''})"

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        # On an error or an interrupt (Ctrl-C, SIGTERM), running jobs are not waited for.
        self.close(kill=exc_type is not None)


class SequentialExecutor(Executor):
    """Every job in this process, one after the other (the default)."""

    name = "sequential"

    def _results(self, jobs: list[Job], bar: Any) -> Iterator[Any]:
        for job in jobs:
            bar.set_postfix_str(job.name, refresh=False)
            try:
                result = job()
            except Exception as exc:
                raise JobFailed(job.name, _error_text(exc)) from exc
            bar.update()
            yield result


class _InOrder:
    """Results that arrive in any order, released in job order."""

    def __init__(self, n: int) -> None:
        self.results: dict[int, Any] = {}
        self.next = 0
        self.n = n

    def add(self, i: int, result: Any) -> Iterator[Any]:
        if i in self.results or i < self.next:
            return  # a retried job that finished twice: keep the first result only
        self.results[i] = result
        while self.next in self.results:
            yield self.results.pop(self.next)
            self.next += 1


class ProcessExecutor(Executor):
    """``workers`` local processes (default: the number of cores).

    Parameters
    ----------
    workers : int, optional
    context : {"spawn", "forkserver"}
        How workers start; never ``fork`` (torch and numba threads do not survive it).
    """

    name = "processes"

    def __init__(self, workers: int | None = None, context: str = "spawn") -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers}")
        if context not in ("spawn", "forkserver"):
            raise ValueError(f"context must be spawn or forkserver, got {context!r}")
        self.workers = workers or os.cpu_count() or 1
        self.context = context
        self._pool: Any = None

    def _ensure_pool(self) -> Any:
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context(self.context),
                initializer=_watch_parent,
                initargs=(os.getpid(), self.context == "spawn"),
            )
        return self._pool

    def _results(self, jobs: list[Job], bar: Any) -> Iterator[Any]:
        from concurrent.futures import FIRST_COMPLETED, wait

        pool = self._ensure_pool()
        futures = {pool.submit(_run_job, job): i for i, job in enumerate(jobs)}
        order = _InOrder(len(jobs))
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in sorted(done, key=futures.__getitem__):
                    i = futures[future]
                    exc = future.exception()
                    if exc is not None:
                        raise JobFailed(jobs[i].name, _error_text(exc)) from exc
                    bar.update()
                    yield from order.add(i, future.result())
        finally:
            for future in pending:
                future.cancel()

    def close(self, *, kill: bool = False) -> None:
        if self._pool is not None:
            if kill:
                # The pool has no public call to stop running jobs (before Python 3.14).
                for process in list((getattr(self._pool, "_processes", None) or {}).values()):
                    process.terminate()
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor(Executor):
    """Jobs as Ray tasks, on an embedded single-node Ray or a cluster.

    Parameters
    ----------
    address : str
        ``local``: start Ray here with ``workers`` CPUs (default: the number of
        cores), on 127.0.0.1 alone. ``auto`` or ``HOST:PORT``: join a running
        cluster (``ray start --head`` on one machine, ``ray start --address``
        on the others).
    workers : int, optional
        ``local`` only: the CPUs Ray may use.
    max_retries : int
        How many times a task whose worker died (killed, out of memory, a lost
        node) runs again. A job that raises is not retried: it fails.

    Raises
    ------
    ImportError
        Ray is not installed (``pip install "furuta-gym[distributed]"``).
    """

    name = "ray"

    def __init__(self, address: str, workers: int | None = None, max_retries: int = 3) -> None:
        try:
            import ray
        except ImportError:
            raise ImportError('--ray needs Ray: pip install "furuta-gym[distributed]"') from None
        self.address = address
        self.max_retries = max_retries
        self._started = False
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        if not ray.is_initialized():
            if address == "local":
                ray.init(
                    num_cpus=workers or os.cpu_count() or 1,
                    include_dashboard=False,
                    _node_ip_address="127.0.0.1",
                    log_to_driver=False,
                    configure_logging=False,
                )
            else:
                ray.init(address=address, log_to_driver=False, configure_logging=False)
            self._started = True
        self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._remote = ray.remote(num_cpus=1, max_retries=max_retries)(_run_job)

    def _results(self, jobs: list[Job], bar: Any) -> Iterator[Any]:
        import ray
        from ray.exceptions import RayTaskError

        refs = [self._remote.remote(job) for job in jobs]
        index = {ref: i for i, ref in enumerate(refs)}
        order = _InOrder(len(jobs))
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    i = index[ref]
                    try:
                        result = ray.get(ref)
                    except RayTaskError as exc:  # the job raised
                        cause = exc.cause if isinstance(exc.cause, BaseException) else exc
                        raise JobFailed(jobs[i].name, _error_text(cause)) from exc
                    except ray.exceptions.RayError as exc:  # its worker died past the retries
                        raise JobFailed(jobs[i].name, _error_text(exc)) from exc
                    bar.update()
                    yield from order.add(i, result)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self, *, kill: bool = False) -> None:
        if self._started:
            import ray

            ray.shutdown()
            self._started = False


def make_executor(jobs: int | None = None, ray: str | None = None) -> Executor:
    """The executor of ``--jobs`` / ``--ray``: Ray when ``ray`` is given, processes when
    ``jobs`` is (0: the number of cores; 1: sequential), sequential otherwise.

    With ``ray="local"``, ``jobs`` is the number of CPUs Ray may use.
    """
    if ray is not None:
        return RayExecutor(ray, workers=jobs or None)
    if jobs is None or jobs == 1:
        return SequentialExecutor()
    return ProcessExecutor(jobs or None)


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--jobs N`` and ``--ray ADDRESS``."""
    parser.add_argument(
        "--jobs",
        type=int,
        nargs="?",
        const=0,
        default=None,
        metavar="N",
        help="run the jobs in N local processes (--jobs alone: one per core, "
        f"{os.cpu_count()} here; default: one after the other in this process); with "
        "--ray local, the CPUs Ray may use. Every N gives the same numbers",
    )
    parser.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the jobs as Ray tasks: local (an embedded single-node Ray), auto or "
        "HOST:PORT (join a running cluster, furuta-gym installed on every node); "
        'needs pip install "furuta-gym[distributed]"',
    )


def executor_from_args(args: argparse.Namespace) -> Executor:
    """The executor of parsed ``--jobs`` / ``--ray``; UsageError (exit 2) on bad values or
    a missing Ray."""
    jobs, address = getattr(args, "jobs", None), getattr(args, "ray", None)
    if jobs is not None and jobs < 0:
        raise UsageError(f"--jobs must be at least 1, got {jobs}")
    if address is not None:
        address = address.strip()
        if not address:
            raise UsageError("--ray needs an address: local, auto or HOST:PORT")
        if address != "local" and jobs is not None:
            raise UsageError("--jobs with --ray sets the CPUs of --ray local only")
    try:
        return make_executor(jobs, address)
    except ImportError as exc:
        raise UsageError(str(exc)) from None
    except ConnectionError as exc:
        raise UsageError(f"--ray {address}: {exc}") from None
