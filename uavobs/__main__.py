"""``python -m uavobs``: the same command line as the ``uavobs`` script."""

import sys

from uavobs.cli import main

if __name__ == "__main__":
    sys.exit(main())
