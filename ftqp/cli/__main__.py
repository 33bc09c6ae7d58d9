"""``python -m ftqp.cli``: the command line."""

import sys

from ftqp.cli.main import main

sys.exit(main())
