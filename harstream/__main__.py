"""``python -m harstream``."""

import sys

from harstream.cli import main

sys.exit(main())
