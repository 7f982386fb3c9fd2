"""``python -m pinid.cli``: the ``pinid`` command."""

import sys

from . import main

sys.exit(main())
