"""``python -m maglev_gym.experiments``: the command line (:func:`maglev_gym.experiments.cli.main`)."""

import sys

from .cli import main

sys.exit(main())
