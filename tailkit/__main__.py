"""``python -m tailkit``: see `tailkit.cli`."""

import sys

from tailkit.cli import main

sys.exit(main())
