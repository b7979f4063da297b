"""Time per step of exported policies in onnxruntime (one row, one thread, state fed back).

    python -m benchmarks.onnx_step FILE.onnx [FILE.onnx ...] [--steps 2000] [--repeat 5]

Each file is run as the loop of the deploy page (docs/site/deploy.md) runs it: one
observation per call, the ``next_state`` fed back as ``state``, a session with one intra-op
and one inter-op thread (these graphs are a few hundred small operations; more threads only
add synchronization). The files are timed interleaved (:func:`benchmarks.timing.interleaved`),
and the best and median of the repeats are printed in µs per step, wall and CPU.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from benchmarks.timing import Stopwatch, interleaved

__all__ = ["main", "step_timer"]


def step_timer(path: str, steps: int) -> Any:
    """A callable that runs ``steps`` steps of the policy at ``path`` and returns (wall, CPU) s."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    session = ort.InferenceSession(path, options)
    inputs = {i.name: i for i in session.get_inputs()}
    obs = np.zeros((1, inputs["observation"].shape[1]), dtype=np.float32)
    obs[0, 1] = 0.01  # 0.01 rad off upright
    feed: dict[str, np.ndarray] = {"observation": obs}
    stateful = "state" in inputs
    if stateful:
        feed["state"] = np.zeros((1, inputs["state"].shape[1]))

    def run() -> tuple[float, float]:
        if stateful:
            feed["state"] = np.zeros_like(feed["state"])
        with Stopwatch() as watch:
            for _ in range(steps):
                out = session.run(None, feed)
                if stateful:
                    feed["state"] = out[1]
        return watch.seconds

    run()  # warm-up
    return run


def main(argv: list[str] | None = None) -> int:
    """Time each exported policy's step with onnxruntime and print the table."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.onnx_step", description=__doc__)
    parser.add_argument("files", nargs="+", metavar="FILE.onnx")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    runs = {f: step_timer(f, args.steps) for f in args.files}
    result = interleaved(runs, args.repeat, {f: args.steps for f in args.files})
    print(f"{'file':40s} µs/step: best  median  (CPU best)")
    for name, r in result.items():
        print(
            f"{name:40s} {1e6 / r['per_s']:11.0f} {1e6 / r['median_per_s']:7.0f}"
            f"  ({1e6 / r['cpu_per_s']:.0f})"
        )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
