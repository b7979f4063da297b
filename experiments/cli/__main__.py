"""``python -m experiments.cli``: the ``furuta`` command."""

import sys

from experiments.cli import main

sys.exit(main())
