"""The measurements of ``furuta bench``, one importable function per measurement.

Every function returns plain dicts of figures (JSON-ready) and prints nothing
but optional progress lines; :mod:`experiments.cli.bench` runs them, prints the
table with the project's speed targets and writes the JSON.

* :mod:`benchmarks.timing`: best-of-repeats timers, interleaved comparisons.
* :mod:`benchmarks.kernels`: the bare RK4 kernel (the integration alone).
* :mod:`benchmarks.single`: one env through ``gymnasium.make``, against CartPole-v1.
* :mod:`benchmarks.vector`: the native vector env at several N, the kernel, the bare RK4.
* :mod:`benchmarks.sb3`: SB3 DummyVecEnv against the native VecEnv, and PPO with each.
* :mod:`benchmarks.startup`: cold start, LMI synthesis time, memory.

* :mod:`benchmarks.soak`: the vector env stepped for a long time.
* :mod:`benchmarks.loopback`: a command in a loopback-only network namespace (the Ray tests).

These are benchmarks, not timed tests: the machine may be shared, so every
figure is the best of several repeats, and the figures that are compared with
each other are measured in the same process, interleaved.

What it may import: :mod:`furuta_gym`, :mod:`baselines` and :mod:`agents`, not
:mod:`experiments` (checked by ``lint-imports`` and tests/test_imports.py); the two
studies above are the one known exception until they move.
"""
