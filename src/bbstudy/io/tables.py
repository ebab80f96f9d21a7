"""Parquet tables with provenance, written atomically and reproducibly."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from bbstudy.io.atomic import atomic_output
from bbstudy.io.provenance import decode_provenance, provenance_metadata

__all__ = ["PARQUET_OPTIONS", "read_table", "write_table"]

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


def write_table(
    df: pd.DataFrame,
    path: str | os.PathLike,
    cfg: Mapping,
    seed: int | None = None,
    extra: Mapping[str, Any] | None = None,
) -> None:
    """Write a DataFrame to Parquet with provenance.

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

    Notes
    -----
    The provenance goes into the Arrow schema metadata beside pandas' own. The same
    ``df``, ``cfg``, ``seed`` and ``extra`` give the same bytes (fixed writer settings,
    no timestamp).
    """
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta.update({k.encode("utf-8"): v.encode("utf-8") for k, v in provenance_metadata(cfg, seed, extra).items()})
    table = table.replace_schema_metadata(meta)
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
    """
    table = pq.read_table(str(path))
    return table.to_pandas(), decode_provenance(table.schema.metadata or {})
