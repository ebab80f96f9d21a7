"""``python -m bbstudy`` and the ``bbstudy`` console script.

The launcher imports the command line itself, so that Ctrl-C during those imports (about
0.3 s, before :func:`bbstudy.cli.main` can catch it) also ends in one line, exit 130.
"""

import sys


def launch() -> int:
    """Import and run :func:`bbstudy.cli.main`; Ctrl-C at any moment is one line."""
    try:
        from bbstudy.cli import main

        return main()
    except KeyboardInterrupt:
        sys.stderr.write("bbstudy: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(launch())
