"""``python -m bbstudy``: the same as the ``bbstudy`` console script."""

import sys

from bbstudy.cli import main

if __name__ == "__main__":
    sys.exit(main())
