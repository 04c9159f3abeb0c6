"""``python -m teleor``: the same as the ``teleor`` command."""

import sys

from teleor.cli import main

sys.exit(main())
