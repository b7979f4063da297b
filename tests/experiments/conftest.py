"""tests/experiments: its shared helpers (executor_case.py) importable by name.

The suite runs with ``--import-mode=importlib``, which puts no test folder on
``sys.path``; the Ray test's subprocess (ray_kill_worker.py) gets this folder
on its PYTHONPATH instead.
"""

import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)
