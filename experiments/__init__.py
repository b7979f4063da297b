"""experiments package of furuta-gym."""
