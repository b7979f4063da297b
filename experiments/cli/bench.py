"""Benchmark the simulator and print the figures against the project's speed targets.

The targets (MISS in the table when one is not met): a single env at least 1.5 x
CartPole-v1's steps/s in the same run; the vector env at least 500,000
env-steps/s and at least half the bare RK4's rate at N = 1024; SB3's rollout
collection with the native VecEnv at least 2 x DummyVecEnv's; a cold start
under 3 s; the whole run under 2 minutes.

One run measures, side by side (the scripts are in benchmarks/):

* single-env steps/s through gymnasium.make: FurutaHold-v0 (also with sensor
  and torque noise), FurutaNav-v0, and Gymnasium's CartPole-v1, interleaved;
* the native vector env (gymnasium.make_vec, vector_entry_point) at
  N = 1, 64, 1024, 4096 under the paper's controller (episodes end at the time
  limit) and under zero torque (every pendulum falls and is reset within
  0.6 s), its compiled kernel alone, and the bare RK4 (the integration alone);
* SB3 at N = 16: DummyVecEnv of single envs against the native VecEnv
  (env.step alone), then PPO's rollout collection and training steps/s with
  each at N = 16 and N = 64 (agents/hyperparams/ppo.yml, VecNormalize, one
  torch thread as furuta train), with the CPU time per step of the policy's
  forward pass, of VecNormalize and of env.step;
* the LMI synthesis time, the cold start in fresh interpreters, and memory.

Every figure is given per CPU second and per wall-clock second, the best of
--repeat runs (medians are in the JSON). Everything measured runs on one core
(numba without threads, one torch thread), so on an idle machine the two
agree; on a shared one the wall clock also counts the waits for a core, and
the verdicts use the CPU time. These are benchmarks, not tests: the exit
status is 0 even when a target is missed (MISS in the table).

Examples:
  furuta bench                          # everything, about 75 s
  furuta bench --quick                  # about 12 s: every measurement, tiny sizes
  furuta bench --only single vector --repeat 5 --out bench.json
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

HELP = "benchmark the envs, the vector envs, PPO's collection, the LMI and the cold start"

SECTIONS = ("single", "vector", "sb3", "lmi", "startup")

#: Sizes of the full run and of --quick.
FULL = {
    "single_steps": 20_000,
    "vector_sizes": (1, 64, 1024, 4096),
    "vector_budget": 200_000,
    "sb3_envs": 16,
    "sb3_steps": 1000,
    "ppo_envs": (16, 64),
    "ppo_rollout": 4096,  # env-steps per rollout: n_steps = 4096 / N (256 at N=16, as ppo.yml)
}
QUICK = {
    "single_steps": 2000,
    "vector_sizes": (1, 64, 1024),
    "vector_budget": 20_000,
    "sb3_envs": 16,
    "sb3_steps": 100,
    "ppo_envs": (16,),
    "ppo_rollout": 256,
}
TARGET_N = 1024  # the vector-env target's N
BUDGET_S = 120.0  # the whole run, s


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta bench`` to ``parser``."""
    parser.add_argument(
        "--quick", action="store_true", help="tiny sizes and one repeat: a smoke test in seconds"
    )
    parser.add_argument(
        "--repeat", type=int, default=None, help="repeats per figure (default 3, 1 with --quick)"
    )
    parser.add_argument(
        "--only",
        nargs="+",
        choices=SECTIONS,
        metavar="SECTION",
        help=f"run only these sections ({', '.join(SECTIONS)})",
    )
    parser.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        help="torch.set_num_threads for PPO (default 1, as furuta train)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of envs and actions (default 0)")
    parser.add_argument("--out", metavar="FILE.json", help="also write the results as JSON")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    parser.add_argument(
        "--soak",
        type=_steps,
        metavar="N",
        help="instead: a soak test, N env steps of the vector env (FurutaNav-v0, randomized, "
        "noisy) with random maximal and uniform actions; prints the non-finite count and the "
        "RSS growth (e.g. --soak 1e7)",
    )
    parser.add_argument(
        "--soak-envs",
        type=_steps,
        default=1024,
        metavar="K",
        help="parallel envs of the soak test (default 1024)",
    )


def _steps(text: str) -> int:
    """argparse type: a positive whole number, 1e7-style accepted."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of steps, got {text!r}") from None
    if not value.is_integer() or value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive whole number, got {text}")
    return int(value)


def _run_soak(args: argparse.Namespace, progress) -> int:
    from benchmarks.soak import soak

    result = soak(args.soak, num_envs=args.soak_envs, seed=args.seed, progress=progress)
    growth = result["rss_growth_mb"]
    memory = (
        f"RSS {result['rss_start_mb']:.1f} MB after warm-up, {result['rss_end_mb']:.1f} MB at "
        f"the end: growth {growth:+.2f} MB"
        if growth is not None
        else "RSS: not measurable on this platform"
    )
    print(
        f"furuta bench --soak: {result['steps']:,} steps of {result['env_id']} "
        f"({result['num_envs']} envs) in {result['wall_s']:.0f} s "
        f"({result['steps_per_s']:,.0f} steps/s)\n"
        f"  non-finite observations {result['nonfinite_obs']}, rewards "
        f"{result['nonfinite_rewards']}; diverged steps {result['diverged']}; "
        f"episodes {result['episodes']:,}\n  {memory}"
    )
    if args.out:
        from furuta_gym.runinfo import atomic_write_json, provenance

        path = atomic_write_json(
            args.out, {"soak": result, "seed": args.seed, "provenance": provenance()}
        )
        print(f"wrote {path}")
    return 0


def _import_benchmarks() -> None:
    """Make ``benchmarks`` importable: installed, or from the source tree beside experiments/."""
    try:
        import benchmarks  # noqa: F401
    except ModuleNotFoundError:
        root = Path(__file__).resolve().parents[2]
        if not (root / "benchmarks" / "__init__.py").is_file():
            raise
        sys.path.insert(0, str(root))


# ------------------------------------------------------------------ sections
def _single(sizes: dict[str, Any], repeat: int, seed: int, progress) -> dict[str, Any]:
    from benchmarks.single import single_env_rates

    progress("single envs: FurutaHold-v0 (plain, noisy), FurutaNav-v0, CartPole-v1")
    return single_env_rates(steps=sizes["single_steps"], repeat=repeat, seed=seed)


def _vector(sizes: dict[str, Any], repeat: int, seed: int, progress) -> list[dict[str, Any]]:
    from benchmarks.vector import vector_rates

    out = []
    for n in sizes["vector_sizes"]:
        progress(f"vector envs (hold, nav; hinf, zero), kernel and bare RK4 at N={n}")
        out.append(vector_rates(n, budget=sizes["vector_budget"], repeat=repeat, seed=seed))
    return out


def _sb3(sizes: dict[str, Any], repeat: int, seed: int, threads: int, progress) -> dict[str, Any]:
    n = sizes["sb3_envs"]
    progress(f"SB3 VecEnvs, env.step alone, N={n} (importing torch and SB3 first)")
    from benchmarks.sb3 import ppo_rates, vec_env_rates

    env_rates = vec_env_rates("FurutaHold-v0", n, sizes["sb3_steps"], repeat, seed)
    ppo = []
    for n_ppo in sizes["ppo_envs"]:
        ppo.append(
            ppo_rates(
                "FurutaHold-v0",
                n_ppo,
                rollouts=repeat,
                n_steps=sizes["ppo_rollout"] // n_ppo,
                torch_threads=threads,
                seed=seed,
                progress=progress,
            )
            | {"num_envs": n_ppo}
        )
    return {"num_envs": n, "env_step": env_rates, "ppo": ppo}


def _lmi(repeat: int, progress) -> dict[str, Any]:
    progress("LMI synthesis (importing cvxpy, then Clarabel solves)")
    from benchmarks.startup import lmi_synthesis

    return lmi_synthesis(repeat)


def _startup(repeat: int, quick: bool, progress) -> dict[str, Any]:
    from benchmarks.startup import cold_start, memory

    progress("cold start in fresh interpreters")
    return {"cold_start": cold_start(repeat, warm_up=not quick), "memory": memory()}


# --------------------------------------------------------------------- table
def _n(value: float | None, digits: int = 0) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:,.{digits}f}"


def _at(results: dict[str, Any], n: int) -> dict[str, Any] | None:
    for row in results.get("vector", []):
        if row["num_envs"] == n:
            return row
    return None


def _env_row(results: dict[str, Any], env_id: str, n: int, policy: str) -> dict[str, Any] | None:
    for row in (_at(results, n) or {}).get("envs", []):
        if (row["env_id"], row["policy"]) == (env_id, policy):
            return row
    return None


def _ratio(a: dict[str, Any] | None, b: dict[str, Any] | None, key: str) -> float | None:
    if not a or not b or not a.get(key) or not b.get(key):
        return None
    return a[key] / b[key]


def targets(results: dict[str, Any], elapsed: float | None) -> list[dict[str, Any]]:
    """The speed targets (see the module docstring) that the run measured.

    Each is ``{"target", "cpu", "wall", "basis", "bound", "unit", "passed"}``:
    the figure per CPU second and per wall-clock second, and which of them the
    verdict uses: CPU time for the throughputs (the cost on one core, whatever
    else runs on the machine), the wall clock for the latencies (cold start,
    the run's duration).
    """
    out = []

    def add(name, cpu, wall, bound, unit, basis="cpu"):
        value = cpu if basis == "cpu" else wall
        at_most = unit == "s"
        passed = None if value is None else (value <= bound if at_most else value >= bound)
        out.append(
            {
                "target": name,
                "cpu": cpu,
                "wall": wall,
                "basis": basis,
                "bound": bound,
                "unit": unit,
                "passed": passed,
            }
        )

    single = results.get("single")
    if single:
        hold, cartpole = single["FurutaHold-v0"], single["CartPole-v1"]
        add(
            "single env >= 1.5 x CartPole-v1 (same run)",
            _ratio(hold, cartpole, "cpu_per_s"),
            _ratio(hold, cartpole, "per_s"),
            1.5,
            "x",
        )
    row = _env_row(results, "FurutaHold-v0", TARGET_N, "hinf")
    if row is not None:
        add(
            f"vector env >= 500,000 env-steps/s at N={TARGET_N}",
            row["cpu_per_s"],
            row["per_s"],
            500_000,
            "/s",
        )
        at = _at(results, TARGET_N)
        assert at is not None  # (row is one of its envs)
        bare = at["bare_rk4"]
        add(
            f"vector env >= 1/2 the bare RK4's steps/s at N={TARGET_N}",
            _ratio(row, bare, "cpu_per_s"),
            _ratio(row, bare, "per_s"),
            0.5,
            "x",
        )
    sb3 = results.get("sb3")
    for ppo in sb3["ppo"] if sb3 else []:
        native, dummy = ppo["native"]["collect"], ppo["dummy"]["collect"]
        add(
            f"PPO collects >= 2 x faster, native vs Dummy, N={ppo['num_envs']}",
            _ratio(native, dummy, "cpu_per_s"),
            _ratio(native, dummy, "per_s"),
            2.0,
            "x",
        )
    startup = results.get("startup")
    if startup:
        cold = startup["cold_start"]
        add(
            "cold start <= 3 s (compiled code cached)",
            cold["best_cpu_s"],
            cold["best_s"],
            3.0,
            "s",
            "wall",
        )
    if elapsed is not None:
        add("furuta bench < 2 min", None, elapsed, BUDGET_S, "s", "wall")
    return out


def _k(value: float | None) -> str:
    """A rate in thousands or millions: 19468 -> "19.5k", 808604 -> "809k", 1.03e6 -> "1.03M"."""
    if value is None or not math.isfinite(value):
        return "-"
    if value >= 1e6:
        return f"{value / 1e6:.2f}M"
    return f"{value / 1e3:.1f}k" if value < 1e5 else f"{value / 1e3:.0f}k"


def _rates(row: dict[str, Any] | None, short: bool = False) -> str:
    """``"cpu (wall)"`` rates of a summary, for a table cell."""
    if row is None:
        return "-"
    fmt = _k if short else _n
    return f"{fmt(row['cpu_per_s'])} ({fmt(row['per_s'])})"


def table(results: dict[str, Any], checks: list[dict[str, Any]]) -> str:
    """The printed report: per CPU second, and wall clock in brackets."""
    lines: list[str] = ["figures: per CPU second (per wall-clock second), best of the repeats", ""]
    single = results.get("single")
    if single:
        cartpole = single["CartPole-v1"]
        lines.append("single env through gymnasium.make")
        lines.append(f"  {'env':28s} {'steps/s':>24} {'x CartPole':>11}")
        for name, row in single.items():
            ratio = _ratio(row, cartpole, "cpu_per_s")
            lines.append(f"  {name:28s} {_rates(row):>24} {_n(ratio, 2):>11}")
        lines.append("")
    vector = results.get("vector")
    if vector:
        lines.append("vector env (make_vec, vector_entry_point; envs.step only), env-steps/s")
        head = ["N", "hold/hinf", "hold/zero", "nav/hinf", "nav/zero", "kernel", "bare RK4"]
        lines.append("  " + f"{head[0]:>5}" + "".join(f"{h:>14}" for h in head[1:]))
        for at in vector:
            n = at["num_envs"]
            cells = [
                _env_row(results, env_id, n, policy)
                for env_id in ("FurutaHold-v0", "FurutaNav-v0")
                for policy in ("hinf", "zero")
            ]
            cells += [at["kernel"], at["bare_rk4"]]
            lines.append("  " + f"{n:>5}" + "".join(f"{_rates(c, True):>14}" for c in cells))
        lines += [
            "  hinf: the paper's controller (16), episodes end at the time limit; zero: no torque,",
            "  every env falls and is reset within 0.6 s; kernel: FurutaBatch.step alone (hold);",
            "  bare RK4: the 10 RK4 substeps of a step alone",
            "",
        ]
    sb3 = results.get("sb3")
    if sb3:
        names = {
            "dummy": "DummyVecEnv(gym.make)",
            "native": "FurutaSB3VecEnv",
            "native_info": "FurutaSB3VecEnv, all infos",
        }
        lines.append(f"SB3 VecEnv.step alone, N={sb3['num_envs']}, env-steps/s")
        for kind, rates in sb3["env_step"].items():
            lines.append(f"  {names[kind]:28s} {_rates(rates):>24}")
        lines.append("")
    for ppo in sb3["ppo"] if sb3 else []:
        hp = ppo["hyperparams"]
        lines.append(
            f"PPO, N={ppo['num_envs']} ({Path(hp['source']).name}, n_steps {hp['n_steps']}, "
            f"batch {hp['batch_size']}, n_epochs {hp['n_epochs']}, VecNormalize; "
            f"torch threads {ppo['torch_threads']})"
        )
        columns = ("collect env-steps/s", "train env-steps/s", "policy", "VecNormalize", "env.step")
        lines.append(f"  {'VecEnv':23s}" + "".join(f"{h:>22}" for h in columns[:2]))
        lines[-1] += "   CPU us per step:" + "".join(f"{h:>13}" for h in columns[2:])
        for kind in ("dummy", "native"):
            p = ppo[kind]
            rate_cells = f"{_rates(p['collect']):>22}{_rates(p['train']):>22}"
            us = p["per_step_us"]
            parts = (us["policy"], us["vec_normalize"], us["env_step"])
            lines.append(
                f"  {names[kind]:23s}{rate_cells}"
                + " " * 18
                + "".join(f"{_n(v):>13}" for v in parts)
            )
        lines.append("")
    lmi = results.get("lmi")
    if lmi:
        lines.append(
            f"LMI synthesis (Theorem 1, published model, PAPER_C1/D12): {lmi['best_s']:.3f} s "
            f"(first {lmi['first_s']:.3f} s; importing cvxpy {lmi['import_s']:.2f} s), "
            f"gamma = {lmi['gamma']:.4f}"
        )
    startup = results.get("startup")
    if startup:
        cold, mem = startup["cold_start"], startup["memory"]
        ph = cold["phases"]
        lines.append(
            f"cold start: {cold['best_cpu_s']:.2f} s CPU, {cold['best_s']:.2f} s wall (best of "
            f"{len(cold['runs_s'])}; first run {cold['first_s']:.2f} s); in the child: import "
            f"{ph['import_s']:.2f} s, first reset {ph['first_reset_s']:.2f} s (numba loads its "
            f"cache), first step {ph['first_step_s']:.3f} s; torch imported: "
            f"{'yes' if ph['torch_imported'] else 'no'}"
        )
        per_env = mem["state_bytes_per_env"]
        lines.append(
            f"memory: peak RSS {mem['peak_rss_mb']:.0f} MB (this run), "
            f"{_n(ph['peak_rss_mb'])} MB (cold start); simulator state "
            f"{per_env['hold']:.0f} B/env (hold), {per_env['nav']:.0f} B/env (nav)"
        )
    if lmi or startup:
        lines.append("")
    if checks:
        lines.append(f"  {'targets':58s} {'CPU time':>12} {'wall clock':>12}")
        for c in checks:
            verdict = {True: "PASS", False: "MISS", None: "-"}[c["passed"]]
            digits = 0 if c["unit"] == "/s" else 2
            figures = []
            for basis in ("cpu", "wall"):
                mark = "*" if basis == c["basis"] else " "
                figures.append(f"{_n(c[basis], digits) + ' ' + c['unit']:>11}{mark}")
            lines.append(f"  {c['target']:58s} " + " ".join(figures) + f" {verdict}")
        lines.append(
            "  * the figure of the verdict: CPU time for throughputs, wall clock for latencies"
        )
    return "\n".join(lines)


# ----------------------------------------------------------------------- run
def run(args: argparse.Namespace) -> int:
    """Run ``furuta bench`` with the parsed ``args``; return the exit status."""
    from experiments.cli.common import check_out_file

    check_out_file(args.out, "--out")  # a FIFO, device or symlink: refused, before the work

    from experiments.errors import UsageError

    repeat = args.repeat if args.repeat is not None else (1 if args.quick else 3)
    if repeat < 1:
        raise UsageError(f"--repeat must be at least 1, got {repeat}")
    if args.torch_threads < 1:
        raise UsageError(f"--torch-threads must be at least 1, got {args.torch_threads}")
    sections = tuple(args.only) if args.only else SECTIONS
    sizes = QUICK if args.quick else FULL
    _import_benchmarks()
    from benchmarks.timing import Progress

    progress = Progress(enabled=not args.quiet)
    if args.soak is not None:
        return _run_soak(args, progress)
    start = time.perf_counter()
    load_start = os.getloadavg() if hasattr(os, "getloadavg") else None
    results: dict[str, Any] = {}
    if "single" in sections:
        results["single"] = _single(sizes, repeat, args.seed, progress)
    if "vector" in sections:
        results["vector"] = _vector(sizes, repeat, args.seed, progress)
    if "sb3" in sections:
        results["sb3"] = _sb3(sizes, repeat, args.seed, args.torch_threads, progress)
    if "lmi" in sections:
        results["lmi"] = _lmi(repeat, progress)
    if "startup" in sections:
        results["startup"] = _startup(repeat, args.quick, progress)
    elapsed = time.perf_counter() - start
    complete = sections == SECTIONS and not args.quick
    checks = targets(results, elapsed if complete else None)

    mode = "quick" if args.quick else "full"
    load = f", load average {load_start[0]:.1f}" if load_start else ""
    print(
        f"furuta bench ({mode}, best of {repeat}; {os.cpu_count()} CPUs{load}) in {elapsed:.1f} s\n"
    )
    print(table(results, checks))
    if args.out:
        from furuta_gym.runinfo import atomic_write_json, provenance

        path = atomic_write_json(
            args.out,
            {
                "config": {
                    "quick": args.quick,
                    "repeat": repeat,
                    "sections": list(sections),
                    "seed": args.seed,
                    "torch_threads": args.torch_threads,
                    "sizes": sizes,
                    "cpus": os.cpu_count(),
                    "load_average_start": load_start,
                    "load_average_end": os.getloadavg() if load_start else None,
                },
                "provenance": provenance(),
                "elapsed_s": elapsed,
                "results": results,
                "targets": checks,
            },
        )
        print(f"\nwrote {path}")
    return 0
