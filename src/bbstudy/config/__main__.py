"""``python -m bbstudy.config FILE...``: check config files as Snakemake will layer them.

The Makefile runs it before Snakemake, which reads each ``--configfile`` itself, before
the Snakefile's own check, and answers an unreadable one with a traceback.
"""

from __future__ import annotations

import sys

from bbstudy.config import ConfigError, load_config


def main(argv: list[str] | None = None) -> int:
    """Exit 0 when the files load and validate, else 2 after one line on stderr."""
    paths = list(sys.argv[1:] if argv is None else argv)
    try:
        load_config(paths or None)
    except ConfigError as error:
        sys.stderr.write(f"{error}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
