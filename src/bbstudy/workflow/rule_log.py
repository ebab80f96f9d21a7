"""The Snakemake side of a stage: its keyword arguments, its log file, its threads.

``workflow/scripts/stage.py``, the one script of every rule, uses these three to call
``bbstudy.stages.<rule name>``.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import sys
import traceback
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from bbstudy.io import progress
from bbstudy.io.os_errors import os_error_hint

__all__ = ["environment_fault_line", "logged", "stage_arguments", "stage_name", "use_threads"]


def _is_range(value: Any) -> bool:
    # a name for several entries (`shards=expand(...)`) gives a Namedlist, which has keys()
    return isinstance(value, list) and hasattr(value, "keys")


def _named(items: Any, what: str, rule: str, paths: bool) -> dict[str, Any]:
    """The named entries of a Snakemake ``Namedlist`` (paths as plain ``str``); every
    entry must have a name, or its stage would not receive it."""
    named = dict(items.items())
    if sum(len(v) if _is_range(v) else 1 for v in named.values()) != len(items):
        raise TypeError(f"rule {rule}: every {what} entry needs a name (its stage takes it by keyword)")
    if not paths:
        return named
    return {name: [str(p) for p in v] if _is_range(v) else str(v) for name, v in named.items()}


def stage_arguments(smk: Any) -> dict[str, Any]:
    """The keyword arguments of the rule's stage: the named ``params``, ``input``,
    ``output`` and ``wildcards`` of the rule, and, when the params name a ``stage`` slice
    of the config, the whole config as ``config`` (the convention of
    :mod:`bbstudy.stages`).

    Parameters
    ----------
    smk : snakemake.script.Snakemake
        The ``snakemake`` object of a rule's script.

    Raises
    ------
    TypeError
        An unnamed entry, or one name used twice (say an input and an output).
    """
    kwargs: dict[str, Any] = {}
    parts = [
        ("params", smk.params, False),
        ("input", smk.input, True),
        ("output", smk.output, True),
        ("wildcards", smk.wildcards, True),
    ]
    for what, items, paths in parts:
        for name, value in _named(items, what, smk.rule, paths).items():
            if name in kwargs or name == "config":
                raise TypeError(f"rule {smk.rule}: {what} {name!r} is named like another argument of its stage")
            kwargs[name] = value
    if "stage" in kwargs:
        kwargs["config"] = smk.config
    return kwargs


def stage_name(rule: str, stages: Iterable[str]) -> str:
    """The stage of a rule: its name, or, for a rule imported into another workflow under a
    prefix (``use rule * from bbstudy as bbstudy_*``), the longest stage name it ends with.

    Raises ``LookupError`` when no stage matches."""
    names = set(stages)
    if rule in names:
        return rule
    matches = [name for name in names if rule.endswith(name)]
    if not matches:
        raise LookupError(f"rule {rule}: no stage of that name (bbstudy.stages)")
    return max(matches, key=len)


@contextlib.contextmanager
def logged(path: str) -> Iterator[None]:
    """Send this stage's logging, its progress (a line per
    :data:`bbstudy.io.progress.LINE_INTERVAL` seconds, with the ETA) and any traceback to
    the rule's ``log:`` file."""
    handler = logging.FileHandler(path, mode="w")
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    try:
        with progress.to_log():
            yield
    except OSError as exc:  # a fault of the environment (a full disk, a lost mount): one line
        with contextlib.suppress(OSError), Path(path).open("a") as fh:  # the log's disk may be the full one
            traceback.print_exc(file=fh)
        sys.stderr.write(environment_fault_line(exc) + "\n")
        raise SystemExit(1) from None
    except BaseException:
        with Path(path).open("a") as fh:
            traceback.print_exc(file=fh)
        traceback.print_exc(file=sys.stderr)
        raise
    finally:
        root.removeHandler(handler)
        handler.close()


def environment_fault_line(exc: OSError) -> str:
    """``bbstudy: error: <path>: <the OS's reason>`` for an ``OSError`` of a job, and what
    to do where the package can say (:func:`bbstudy.io.os_errors.os_error_hint`: a full
    device, a folder where a file goes, a read-only place)."""
    hint = os_error_hint(exc)
    reason = os.strerror(exc.errno) if exc.errno else " ".join(str(exc).split())
    if not exc.errno and hint is not None:  # pyarrow's words for a full device
        reason = os.strerror(errno.ENOSPC)
    names = [os.fspath(f) for f in (exc.filename, exc.filename2) if f is not None]
    line = f"bbstudy: error: {' -> '.join(names) + ': ' if names else ''}{reason}"
    return f"{line} ({hint})" if hint else line


def use_threads(threads: int) -> None:
    """Run numba's parallel loops (the Matsuoka integrator) on the rule's ``threads``.

    Without it numba takes every core of the machine, so two shards on two cores, or a
    cluster job given one core on a large node, would oversubscribe. Call it before the
    stage runs: numba, if not loaded yet, reads ``NUMBA_NUM_THREADS`` when it is (so a
    stage without numba does not pay for importing it here).
    """
    n = max(1, min(int(threads), os.cpu_count() or 1))
    numba = sys.modules.get("numba")
    if numba is None:
        os.environ["NUMBA_NUM_THREADS"] = str(n)
    else:
        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
