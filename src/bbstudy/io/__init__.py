"""Output files of the pipeline: atomic writes, Parquet tables and MCAP logs.

Every file written here carries :func:`bbstudy.io.provenance.provenance_metadata`, is
byte-for-byte reproducible from the same inputs, and appears at its path only once it
is complete.
"""

from bbstudy.io.atomic import atomic_output

__all__ = ["atomic_output"]
