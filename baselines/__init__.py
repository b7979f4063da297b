"""baselines package of furuta-gym."""
