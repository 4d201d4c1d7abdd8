"""``python -m exo_bringup.study``: the ``study`` command."""

import sys

from exo_bringup.study.cli import main

if __name__ == '__main__':
    sys.exit(main())
