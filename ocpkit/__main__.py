"""``python -m ocpkit``: the same as the ``ocpkit`` command."""

import sys

from .cli import main

sys.exit(main())
