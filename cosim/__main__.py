"""``python -m cosim``: the same as the ``cosim`` command."""

import sys

from .cli.main import main

sys.exit(main())
