"""Parquet tables with provenance, written atomically and reproducibly."""

from __future__ import annotations

import errno
import json
import os
import re
import warnings
from collections.abc import Mapping
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from bbstudy.io.atomic import atomic_output
from bbstudy.io.provenance import decode_provenance, provenance_metadata
from bbstudy.io.units import MissingUnitWarning, field_metadata, missing_units

__all__ = ["PARQUET_OPTIONS", "UnreadableTable", "column_units", "read_table", "write_table"]

#: Fixed writer settings: the defaults of pyarrow may change between versions, and a
#: changed default would change the bytes of every output.
PARQUET_OPTIONS: dict[str, Any] = {
    "compression": "zstd",
    "compression_level": 3,
    "row_group_size": 65536,
    "data_page_size": 1 << 20,
    "version": "2.6",
    "data_page_version": "1.0",
    "use_dictionary": True,
    "write_statistics": True,  # min/max/null counts: a function of the data only
    "write_page_index": False,
    "write_page_checksum": False,
    "store_schema": True,
}


class UnreadableTable(pa.ArrowInvalid):
    """An input table that cannot be read as a table of bbstudy's (truncated, corrupted,
    not Parquet, or its provenance not JSON): :attr:`path` names it, :attr:`reason` says
    why in one line. A ``pyarrow.ArrowInvalid`` (so a ``ValueError``), as before."""

    def __init__(self, path: str | os.PathLike, reason: str):
        self.path = os.fspath(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


def _read_failure(path: str | os.PathLike, exc: BaseException) -> UnreadableTable:
    # pyarrow repeats the path in its message: once (in the error's path) is enough
    message = re.sub(r"^(?:Could not open Parquet input source '[^']*':\s*)", "", " ".join(str(exc).split()))
    return UnreadableTable(path, f"not a readable Parquet table ({type(exc).__name__}: {message[:160]})")


def write_table(
    df: pd.DataFrame,
    path: str | os.PathLike,
    cfg: Mapping,
    seed: int | None = None,
    extra: Mapping[str, Any] | None = None,
    units: Mapping[str, str | tuple[str, str]] | None = None,
) -> None:
    """Write a DataFrame to Parquet with provenance and the units of its columns.

    Parameters
    ----------
    df : pandas.DataFrame
        The table; its index is not stored (make it a column if it matters).
    path : path-like
        Target ``.parquet`` file; written atomically (:func:`bbstudy.io.atomic_output`).
    cfg : mapping
        The resolved configuration the table was computed from.
    seed : int, optional
        Seed of the stage (see :func:`bbstudy.io.provenance.provenance_metadata`).
    extra : mapping, optional
        More provenance entries (``bbstudy.<key>``).
    units : mapping, optional
        Units of columns the registry :mod:`bbstudy.io.units` does not know (name ->
        unit or ``(unit, description)``); the registry is the place for the pipeline's.

    Warns
    -----
    MissingUnitWarning
        A physical column (numeric, not a label: :func:`bbstudy.io.units.is_physical`)
        has no unit. The table is written all the same; the test suite turns the warning
        into an error.

    Notes
    -----
    The provenance goes into the Arrow schema metadata beside pandas' own; each column's
    ``unit`` and ``description`` into its field metadata
    (:func:`bbstudy.io.units.field_metadata`), which is not data: the columns, their
    types and values are those of ``pa.Table.from_pandas(df)``. The same ``df``, ``cfg``,
    ``seed``, ``extra`` and ``units`` give the same bytes (fixed writer settings, no
    timestamp).
    """
    table = pa.Table.from_pandas(df, preserve_index=False)
    missing = missing_units(table.schema, units)
    if missing:
        warnings.warn(
            f"{os.fspath(path)}: no unit for column(s) {', '.join(missing)}: add them to bbstudy.io.units.UNITS "
            "(or NON_PHYSICAL for a label)",
            MissingUnitWarning,
            stacklevel=2,
        )
    meta = dict(table.schema.metadata or {})
    meta.update({k.encode("utf-8"): v.encode("utf-8") for k, v in provenance_metadata(cfg, seed, extra).items()})
    fields = [f.with_metadata(md) if (md := field_metadata(f.name, f.type, units)) else f for f in table.schema]
    table = pa.Table.from_arrays(table.columns, schema=pa.schema(fields, metadata=meta))
    with atomic_output(path) as tmp:
        pq.write_table(table, str(tmp), **PARQUET_OPTIONS)


def read_table(path: str | os.PathLike) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a table written by :func:`write_table`.

    Parameters
    ----------
    path : path-like
        ``.parquet`` file.

    Returns
    -------
    df : pandas.DataFrame
        The table.
    provenance : dict
        ``bbstudy.*`` entries, with ``bbstudy.config`` and ``bbstudy.versions``
        JSON-decoded (:func:`bbstudy.io.provenance.decode_provenance`).

    Raises
    ------
    UnreadableTable
        The file is not a readable Parquet table (truncated, corrupted) or its provenance
        is not valid JSON. (An ``OSError``, e.g. a missing file, names ``path``.)
    """
    try:
        table = pq.read_table(str(path))
        return table.to_pandas(), decode_provenance(table.schema.metadata or {})
    except OSError as exc:  # pyarrow's name no file, and its FileNotFoundError no errno either
        if exc.filename is None and exc.errno is not None:
            exc.filename = os.fspath(path)
        elif exc.filename is None and isinstance(exc, FileNotFoundError):
            raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), os.fspath(path)) from exc
        raise
    except (pa.ArrowException, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise _read_failure(path, exc) from exc


def column_units(schema: pa.Schema) -> dict[str, str]:
    """The ``unit`` of each column of a written table's schema that has one (name -> unit)."""
    return {f.name: f.metadata[b"unit"].decode("utf-8") for f in schema if f.metadata and b"unit" in f.metadata}
