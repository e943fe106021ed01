"""``python -m search_planner``: the same as the ``search-planner`` command."""

import sys

from .cli import main

sys.exit(main())
