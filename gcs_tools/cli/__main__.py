"""`python -m gcs_tools.cli`: the same as the console script."""

import sys

from gcs_tools.cli import main

sys.exit(main())
