"""What an output file holds: its size, units and provenance (``bbstudy inspect``)."""

from __future__ import annotations

import struct
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
from mcap.exceptions import McapError

from bbstudy.io.mcap_log import read_mcap_summary
from bbstudy.io.provenance import decode_provenance
from bbstudy.io.tables import column_units
from bbstudy.stages.common import PathLike

__all__ = ["INSPECTABLE", "UnreadableFile", "inspect"]

#: the suffixes of the files bbstudy writes and inspect reads
INSPECTABLE = (".parquet", ".mcap")
#: the deepest nesting of a provenance value inspect prints (bbstudy's config: 5 levels)
MAX_DEPTH = 64
_TOO_DEEP = "its provenance JSON is nested too deeply to decode"


class UnreadableFile(ValueError):
    """Not a readable Parquet or MCAP file; the message says which and why, in one line."""


def _depth(value: Any, limit: int) -> int:
    """Nesting depth of a JSON value (lists and mappings), counted up to ``limit`` + 1."""
    stack, deepest = [(value, 0)], 0
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        if deepest > limit:
            break
        if isinstance(node, Mapping):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, depth + 1) for v in node)
    return deepest


def _checked(prov: dict[str, Any], kind: str) -> dict[str, Any]:
    """``prov`` if it has the shape bbstudy writes (config and versions mappings, not
    nested absurdly deep), else :class:`UnreadableFile`."""
    for key in ("bbstudy.config", "bbstudy.versions"):
        value = prov.get(key)
        if value is not None and not isinstance(value, Mapping):
            raise UnreadableFile(
                f"not a bbstudy {kind} file: its {key} is a JSON {type(value).__name__}, not a mapping"
            )
        if _depth(value, MAX_DEPTH) > MAX_DEPTH:
            raise UnreadableFile(f"not a bbstudy {kind} file: its {key} is nested deeper than {MAX_DEPTH} levels")
    return prov


def inspect(file: PathLike) -> dict[str, Any]:
    """Read the size, units and provenance of a ``.parquet`` table or ``.mcap`` log (reads only).

    Returns
    -------
    summary : dict
        ``path``, ``format`` and ``provenance`` (``bbstudy.*`` keys); for Parquet ``rows``,
        ``columns`` (each name with its unit in brackets when its field metadata has one:
        ``x_b [m]``) and ``units`` (name to unit); for MCAP ``messages``, ``topics``
        (topic to message count) and ``time_offsets`` (run id to the log-time offset of its
        time base [ns]).

    Raises
    ------
    UnreadableFile
        The file is not one of :data:`INSPECTABLE` or cannot be read as one, or its
        provenance has not the shape bbstudy writes (``bbstudy.config`` or
        ``bbstudy.versions`` not a mapping, or nested deeper than :data:`MAX_DEPTH`).
        The values are returned as stored: escaping control characters for a terminal
        is the printer's job (``bbstudy inspect``).
    """
    path = Path(file)
    if path.suffix == ".parquet":
        try:
            pf = pq.ParquetFile(str(path))
            rows, names = pf.metadata.num_rows, pf.schema_arrow.names
            units = column_units(pf.schema_arrow)
            prov = decode_provenance(pf.schema_arrow.metadata or {})
        except RecursionError:
            raise UnreadableFile(f"not a bbstudy Parquet file: {_TOO_DEEP}") from None
        except (pa.ArrowException, OSError, ValueError, UnicodeDecodeError) as exc:
            raise UnreadableFile(f"not a readable Parquet file ({type(exc).__name__})") from None
        prov = _checked(prov, "Parquet")
        return {
            "path": str(path),
            "format": "parquet",
            "rows": rows,
            "columns": [f"{n} [{units[n]}]" if n in units else n for n in names],
            "units": units,
            "provenance": prov,
        }
    if path.suffix == ".mcap":
        try:
            summary = read_mcap_summary(path)
        except RecursionError:
            raise UnreadableFile(f"not a bbstudy MCAP file: {_TOO_DEEP}") from None
        except (McapError, OSError, ValueError, struct.error, KeyError, EOFError) as exc:
            raise UnreadableFile(f"not a readable MCAP file ({type(exc).__name__})") from None
        _checked(summary["provenance"], "MCAP")
        return {
            "path": str(path),
            "format": "mcap",
            "messages": summary["message_count"],
            "topics": dict(summary["message_counts"]),
            "time_offsets": dict(summary["time_offsets"]),
            "provenance": summary["provenance"],
        }
    raise UnreadableFile("must be a " + " or ".join(INSPECTABLE) + " file")
