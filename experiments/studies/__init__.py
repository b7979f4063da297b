"""Studies: scripts that use the whole comparison to answer one design question.

What this room holds: lqg-track's reference shaping chosen on validation episodes
(:mod:`~experiments.studies.track_design`), the learned agents' ablation
(:mod:`~experiments.studies.ablation`), the delay-robust designs compared
(:mod:`~experiments.studies.delay_designs`) and issue 24's seed gate
(:mod:`~experiments.studies.seed_gate`); each runs as ``python -m
experiments.studies.<name>``.

What it may import: every room of experiments (it is the top layer) and every package
below; nothing imports it.
"""
