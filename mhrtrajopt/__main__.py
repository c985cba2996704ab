"""``python -m mhrtrajopt``: the same as the ``mhrtrajopt`` command."""

import sys

from mhrtrajopt.cli import main

sys.exit(main())
