"""Cold start, LMI synthesis time and memory.

* :func:`cold_start` runs, in fresh interpreters, what a user types first::

      python -c "import furuta_gym, gymnasium as gym; e = gym.make('FurutaHold-v0');
                 e.reset(seed=0); e.step(e.action_space.sample())"

  and times the whole process (start, imports, loading the cached compiled
  kernels, exit). The first run may compile the kernels into numba's cache
  (``cache=True`` everywhere): it is reported apart, the target applies to the
  cached runs. The child also reports its phases and whether it imported torch
  (furuta_gym must not) or scipy (numba imports it to find BLAS).
* :func:`lmi_synthesis` times :func:`baselines.hinf.synthesize` on the
  published model with the paper's C1, D12 (cvxpy + Clarabel).
* :func:`memory` gives the peak resident memory of this process and the
  simulator's state per environment.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import time
from typing import Any

__all__ = ["CHILD", "cold_start", "lmi_synthesis", "memory", "peak_rss_mb"]

#: The cold-start program: the one-liner above, plus timers and a JSON report.
CHILD = """\
import time
t0 = time.perf_counter()
import furuta_gym, gymnasium as gym
t1 = time.perf_counter()
e = gym.make("FurutaHold-v0")
t2 = time.perf_counter()
e.reset(seed=0)
t3 = time.perf_counter()
e.step(e.action_space.sample())
t4 = time.perf_counter()
import json, sys
try:  # the high-water mark of this process (ru_maxrss would count the parent's, on Linux)
    with open("/proc/self/status") as f:
        peak = next(int(l.split()[1]) for l in f if l.startswith("VmHWM")) / 1024
except (OSError, StopIteration):
    peak = None
print(json.dumps({
    "import_s": t1 - t0, "make_s": t2 - t1, "first_reset_s": t3 - t2, "first_step_s": t4 - t3,
    "torch_imported": "torch" in sys.modules, "scipy_imported": "scipy" in sys.modules,
    "peak_rss_mb": peak,
}))
"""


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, MB."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024  # bytes on macOS, KB else


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _child() -> tuple[float, float, dict[str, Any]]:
    """(wall s, CPU s, the child's report) of one run of :data:`CHILD`."""
    cpu = _children_cpu()
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", CHILD],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    wall = time.perf_counter() - start
    return wall, _children_cpu() - cpu, json.loads(done.stdout.strip().splitlines()[-1])


def cold_start(repeat: int = 3, warm_up: bool = True) -> dict[str, Any]:
    """Wall and CPU time of the cold-start program in fresh interpreters, s.

    ``warm_up`` runs it once first, apart (it fills numba's cache if needed).
    Returns ``{"first_s", "best_s", "median_s", "runs_s": [...], "best_cpu_s",
    "runs_cpu_s": [...], "phases": {...}}``; ``phases`` is the child's own
    report from the fastest run.
    """
    first = _child()[0] if warm_up else None
    runs = [_child() for _ in range(repeat)]
    walls, cpus = [r[0] for r in runs], [r[1] for r in runs]
    best = min(range(len(runs)), key=lambda k: walls[k])
    return {
        "first_s": first if first is not None else walls[0],
        "best_s": walls[best],
        "median_s": statistics.median(walls),
        "runs_s": walls,
        "best_cpu_s": min(cpus),
        "runs_cpu_s": cpus,
        "phases": runs[best][2],
    }


def lmi_synthesis(repeat: int = 3) -> dict[str, Any]:
    """Time of ``baselines.hinf.synthesize`` on the published model with PAPER_C1, PAPER_D12.

    Returns ``{"import_s" (cvxpy and baselines.hinf), "first_s", "best_s", "median_s",
    "gamma", "K"}``, times in s.
    """
    start = time.perf_counter()
    import cvxpy  # noqa: F401  (baselines.hinf imports it on first use)

    from baselines.hinf import synthesize
    from baselines.paper import PAPER_C1, PAPER_D12
    from furuta_gym.linear import published_model

    import_s = time.perf_counter() - start
    A, B1, B2 = published_model()
    times: list[float] = []
    result = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = synthesize(A, B1, B2, PAPER_C1, PAPER_D12)
        times.append(time.perf_counter() - start)
    assert result is not None  # (repeat >= 1)
    return {
        "import_s": import_s,
        "first_s": times[0],
        "best_s": min(times),
        "median_s": statistics.median(times),
        "gamma": result.gamma,
        "K": result.K.ravel().tolist(),
    }


def memory(num_envs: int = 4096) -> dict[str, Any]:
    """Peak memory of this process and the simulator state per env, for both tasks.

    Returns ``{"peak_rss_mb", "state_bytes_per_env": {task: bytes}, "num_envs"}``.
    """
    import numpy as np

    from furuta_gym.batch import FurutaBatch
    from furuta_gym.config import FurutaConfig

    per_env = {}
    for task in ("hold", "nav"):
        batch = FurutaBatch(FurutaConfig(task=task), num_envs)
        rngs = [np.random.default_rng(i) for i in range(num_envs)]
        batch.reset_envs(np.arange(num_envs), rngs)  # sizes the command schedules
        arrays: tuple[np.ndarray, ...] = (
            batch.coef,
            batch.mag,
            batch.x,
            batch.fs,
            batch.ist,
            batch.sched,
        )
        arrays += (batch.ring, batch.noise, batch.obs)
        per_env[task] = sum(a.nbytes for a in arrays) / num_envs
    return {"peak_rss_mb": peak_rss_mb(), "state_bytes_per_env": per_env, "num_envs": num_envs}
