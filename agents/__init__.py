"""agents package of furuta-gym."""
