"""Running policies: building them by name, playing episodes, spreading the work.

What this room holds: the baselines by name (:mod:`~experiments.run.policies`), the
rollout engine and its shards (:mod:`~experiments.run.rollout`), the executors
(sequential, processes, Ray; :mod:`~experiments.run.executors`) and the shard cache
(:mod:`~experiments.run.shard_cache`).

What it may import: :mod:`experiments.protocol`, :mod:`experiments.errors` and the
packages below experiments.
"""
