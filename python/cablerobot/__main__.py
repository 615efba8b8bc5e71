"""``python -m cablerobot``: the command line (see cablerobot.cli)."""

import sys

from cablerobot.cli import main

sys.exit(main())
