"""``python -m pco COMMAND [options]``: the commands of ``pco.cli`` (also the ``pco`` script)."""

import sys

from pco.cli import main

if __name__ == "__main__":
    sys.exit(main())
