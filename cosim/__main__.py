"""``python -m cosim``: the cosim command (see :mod:`cosim.cli`)."""

import sys

from cosim.cli import main

sys.exit(main())
