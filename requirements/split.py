"""Write the lock files of ``make lock`` from pip-compile's output.

``runtime.txt`` is pip-compile's lock of the package and its ``cluster`` extra; the full
lock adds the ``test``, ``docs`` and ``dev`` extras under the runtime pins (``-c runtime.txt``).
``dev.txt`` gets the packages of the full lock that the runtime one lacks, so that
``pip install --require-hashes -r runtime.txt -r dev.txt`` installs each package once.
Both get a header in place of pip-compile's, and lose the ``-c`` lines of their "via".
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

HEADER = """\
# {what}: every package pinned,
# with its hashes (pip-compile --generate-hashes). `make lock` regenerates it after a
# change of the dependencies in pyproject.toml. Installed by `make` with
#   pip install --require-hashes -r requirements/runtime.txt{dev}
"""


def blocks(text: str) -> dict[str, list[str]]:
    """``{package: its lines}`` of a pip-compile file (pin, hashes, "via" comments)."""
    out: dict[str, list[str]] = {}
    current = None
    for line in text.splitlines(keepends=True):
        if re.match(r"[A-Za-z0-9]", line):
            current = line.split("==")[0].lower()
            out[current] = [line]
        elif current and line.startswith("    ") and not re.match(r"\s+#\s+-c ", line):
            out[current].append(line)
        elif not line.startswith("    "):
            current = None
    return out


def main(runtime: str, full: str, dev: str) -> None:
    runtime_blocks = blocks(Path(runtime).read_text())
    full_blocks = blocks(Path(full).read_text())
    for name, lines in runtime_blocks.items():
        pins = [line for line in lines if "==" in line or "--hash" in line]
        if pins != [line for line in full_blocks[name] if "==" in line or "--hash" in line]:
            sys.exit(f"{name}: the full lock does not pin it as runtime.txt does")
    Path(runtime).write_text(
        HEADER.format(what="Runtime lock: the package and its cluster extra", dev="")
        + "".join(line for lines in runtime_blocks.values() for line in lines)
    )
    Path(dev).write_text(
        HEADER.format(
            what="Development lock: the test, docs and dev extras beyond the runtime lock", dev=" -r requirements/dev.txt"
        )
        + "".join(line for name, lines in full_blocks.items() if name not in runtime_blocks for line in lines)
    )


if __name__ == "__main__":
    main(*sys.argv[1:])
