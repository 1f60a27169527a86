"""``python -m tracker.cli``: the command line, as the ``tracker`` command runs it."""

import sys

from .commands import main

if __name__ == "__main__":
    sys.exit(main())
