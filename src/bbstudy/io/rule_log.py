"""Helpers for the Snakemake scripts: logging to the rule's log file."""

from __future__ import annotations

import contextlib
import logging
import sys
import traceback


@contextlib.contextmanager
def logged(path):
    """Send this stage's logging and any traceback to the rule's ``log:`` file."""
    handler = logging.FileHandler(path, mode="w")
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    try:
        yield
    except BaseException:
        with open(path, "a") as fh:
            traceback.print_exc(file=fh)
        traceback.print_exc(file=sys.stderr)
        raise
    finally:
        root.removeHandler(handler)
        handler.close()


def use_threads(threads):
    """Run numba's parallel loops (the Matsuoka integrator) on the rule's ``threads``.

    Without it numba takes every core of the machine, so two shards on two cores, or a
    cluster job given one core on a large node, would oversubscribe.
    """
    import numba

    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
