"""Numbers as text, the one format of every sentence the tables and reports carry."""

from __future__ import annotations

import numpy as np

__all__ = ["number"]


def number(x, digits: int = 3) -> str:
    """A number for a sentence: ``digits`` significant digits for a float, ``nan`` for a
    missing or non-finite one, anything else as ``str``."""
    if x is None or (isinstance(x, (float, np.floating)) and not np.isfinite(x)):
        return "nan"
    if isinstance(x, (float, np.floating)):
        return f"{x:.{digits}g}"
    return str(x)
