"""The protocol: what is played and how it is scored (the lowest room of experiments).

What this room holds: the record types (:mod:`~experiments.protocol.records`:
``PolicySpec``, ``EpisodeSet``), the scenarios and their seeds
(:mod:`~experiments.protocol.scenarios`), the statistics (bootstrap intervals, paired
differences; :mod:`~experiments.protocol.stats`), the per-scenario summaries and
results files' checks (:mod:`~experiments.protocol.aggregate`), the leaderboard's order
(:mod:`~experiments.protocol.ranking`) and the robustness sweeps' scores
(:mod:`~experiments.protocol.robustness`).

What it may import: :mod:`experiments.errors` and the packages below experiments
(:mod:`furuta_gym`, :mod:`baselines`, :mod:`agents`); no other room of experiments
(``lint-imports``).
"""
