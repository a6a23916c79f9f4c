"""``python -m pantodyn.cli``: the same as the ``pantodyn`` command."""

import sys

from . import main

sys.exit(main())
