"""``python -m sharecast.cli``: the same as the ``sharecast`` console script."""

import sys

from . import main

sys.exit(main())
