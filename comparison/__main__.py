"""``python -m comparison`` is the ``spacer-xcheck`` command."""

import sys

from comparison.cli import main

sys.exit(main())
