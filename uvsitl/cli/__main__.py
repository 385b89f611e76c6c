"""`python -m uvsitl.cli`: the same as the console script."""

import sys

from uvsitl.cli import main

sys.exit(main())
