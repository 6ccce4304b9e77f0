"""``python -m fivebfive_sim_bridge.demo``: the demo's command line (see :mod:`.cli`)."""

import sys

from .cli import main

if __name__ == '__main__':
    sys.exit(main())
