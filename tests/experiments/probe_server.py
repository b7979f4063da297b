"""Run many ``python -m experiments.cli`` calls cheaply, for tests/experiments/test_probes.py.

Started as ``sys.executable probe_server.py`` (with an address-space cap set by the test), it
imports the project's heavy dependencies once, then, for each job read as JSON from stdin
(``{"argv", "cwd", "stdout", "stderr"}``), forks a child that runs ``experiments.cli`` as
``__main__`` exactly as ``-m`` does (:func:`runpy.run_module`), its stdin ``/dev/null`` and its
output in the job's files. At most ``jobs`` children run at once; one that outlives
``timeout`` seconds is killed (exit -9). Prints ``{"results": [[code, seconds], ...]}``.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
import warnings


def _child(job: dict) -> None:  # pragma: no cover  (runs in the forked child)
    import runpy
    import traceback

    os.chdir(job["cwd"])
    null = os.open(os.devnull, os.O_RDONLY)
    out = os.open(job["stdout"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    err = os.open(job["stderr"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    for src, dst in ((null, 0), (out, 1), (err, 2)):
        os.dup2(src, dst)
    sys.stdin = open(0, closefd=False)
    sys.stdout = open(1, "w", closefd=False)
    sys.stderr = open(2, "w", closefd=False)
    sys.argv = ["furuta", *job["argv"]]
    code = 0
    try:
        runpy.run_module("experiments.cli", run_name="__main__", alter_sys=True)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:  # what the interpreter would print for an uncaught exception
        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def main() -> None:
    warnings.filterwarnings("ignore", category=RuntimeWarning, module="runpy")
    request = json.load(sys.stdin)
    import agents  # noqa: F401  (torch, SB3: imported once, shared by every child)

    jobs = request["jobs"]
    results: list[list[float] | None] = [None] * len(jobs)
    running: dict[int, tuple[int, float]] = {}
    pending = list(range(len(jobs)))
    while pending or running:
        while pending and len(running) < request["workers"]:
            i = pending.pop(0)
            pid = os.fork()
            if pid == 0:
                _child(jobs[i])
            running[pid] = (i, time.monotonic())
        pid, status = os.waitpid(-1, os.WNOHANG)
        if pid == 0:
            now = time.monotonic()
            for child, (_, start) in list(running.items()):
                if now - start > request["timeout"]:
                    os.kill(child, signal.SIGKILL)
            time.sleep(0.02)
            continue
        i, start = running.pop(pid)
        code = os.waitstatus_to_exitcode(status)
        results[i] = [code, time.monotonic() - start]
    print(json.dumps({"results": results}))


if __name__ == "__main__":
    main()
