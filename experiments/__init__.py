"""experiments: the ``furuta`` command line and what it runs.

What this room holds, one subpackage per job, lowest layer first (a room imports only
the rooms below it; ``lint-imports`` checks it):

* :mod:`~experiments.errors`: ``UsageError`` and ``JobFailed``; imports nothing.
* :mod:`~experiments.protocol`: record types, scenarios, statistics, aggregation,
  ranking, robustness.
* :mod:`~experiments.run`: policies by name, the rollout engine, executors, shard cache.
* :mod:`~experiments.certify`: certificates, the paper's claims, region of attraction.
* :mod:`~experiments.report`: results files, tables, figures.
* :mod:`~experiments.play`: ``furuta play``.
* :mod:`~experiments.pipeline`: the comparison's graph (design, evaluate, score,
  certify, report).
* :mod:`~experiments.cli`: the ``furuta`` command, one module per subcommand.
* :mod:`~experiments.studies`: design studies run as scripts.

What it may import: every other package (:mod:`furuta_gym`, :mod:`baselines`,
:mod:`agents`, :mod:`benchmarks`); nothing imports it (checked by ``lint-imports`` and
tests/test_imports.py). Library modules raise :class:`~experiments.errors.UsageError`
from :mod:`experiments.errors`, never from the command line.
"""
