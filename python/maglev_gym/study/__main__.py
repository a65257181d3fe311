"""``python -m maglev_gym.study``: the command line (:func:`maglev_gym.study.cli.main`)."""

import sys

from .cli import main

sys.exit(main())
