"""experiments: the ``furuta`` command line and what it runs.

What this room holds: the command line (:mod:`~experiments.cli`, one ``cli_<command>``
module per subcommand, :mod:`~experiments.cli_common`), its errors
(:mod:`~experiments.errors`), the scenarios, the rollout engine
(:mod:`~experiments.evaluate`) and its executors and shard cache, the scoring
(:mod:`~experiments.stats`, :mod:`~experiments.ranking`, :mod:`~experiments.aggregate`,
:mod:`~experiments.robustness`), certificates, the paper's claims
(:mod:`~experiments.claims`), the region of attraction, the comparison pipeline, the
report and its figures, and ``furuta play``.

What it may import: every other package (:mod:`furuta_gym`, :mod:`baselines`,
:mod:`agents`, :mod:`benchmarks`); nothing imports it (checked by ``lint-imports`` and
tests/test_imports.py). Library modules raise :class:`~experiments.errors.UsageError`
from :mod:`experiments.errors`, never from the command line.
"""
