"""Units in the Parquet field metadata of every physical column (``bbstudy.io.units``).

A physical column is a numeric (integer or floating point, not boolean) column that is not
a label (``NON_PHYSICAL``: indices, trial numbers, ranks, status codes).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from bbstudy.config import load_config
from bbstudy.io.tables import column_units, read_table, write_table
from bbstudy.io.units import (
    MIXED,
    NON_PHYSICAL,
    UNITS,
    MissingUnitWarning,
    column_unit,
    is_physical,
)
from bbstudy.stages.inspection import inspect

ROOT = Path(__file__).resolve().parents[2]

#: every unit the registry may use: SI symbols, 1 (dimensionless), count, mixed
VOCABULARY = {"m", "m/s", "kg", "N/m", "N s/m", "s", "rad", "rad/s", "1/m", "1", "count", MIXED}


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def bounce_frame(n=6, matsuoka=False):
    """A bounce table as the Fig. 3 or the Matsuoka stage writes it (the columns of
    experiments.BOUNCE_COLUMNS or MATSUOKA_BOUNCE_COLUMNS)."""
    from bbstudy.studies.experiments import BOUNCE_COLUMNS, MATSUOKA_BOUNCE_COLUMNS

    rng = np.random.default_rng(0)
    data = {}
    for name in MATSUOKA_BOUNCE_COLUMNS if matsuoka else BOUNCE_COLUMNS:
        if name in ("run_id", "engine", "contact_end", "reason", "stiffness_level"):
            data[name] = [f"{name}{i}" for i in range(n)]
        elif name in ("start", "k"):
            data[name] = np.arange(n, dtype=np.int64)
        elif name == "status":
            data[name] = np.zeros(n, dtype=np.int16)
        else:
            data[name] = rng.normal(size=n)
    if not matsuoka:
        data["amplitude_difference"] = np.full(n, np.nan)
    return pd.DataFrame(data)


def test_registry_units_are_from_the_vocabulary():
    assert {unit for unit, _ in UNITS.values()} <= VOCABULARY
    assert all(description for _, description in UNITS.values())
    assert not set(UNITS) & set(NON_PHYSICAL)
    assert column_unit("ev3_abs") == ("1", "eigenvalue 3: abs")
    assert column_unit("p2_v_b")[0] == "1" and column_unit("branch0_im")[0] == "1"
    assert column_unit("no_such_column") is None


def test_physical_means_numeric_and_not_a_label():
    assert is_physical("apex", pa.float64()) and is_physical("starts", pa.int64())
    assert not is_physical("k", pa.int64()) and not is_physical("status", pa.int16())  # labels
    assert not is_physical("ok", pa.bool_()) and not is_physical("value", pa.large_string())
    assert not is_physical("failure_reason", pa.null())


def test_write_table_puts_units_into_the_field_metadata(cfg, tmp_path):
    df = bounce_frame()
    path = tmp_path / "bounces.parquet"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no MissingUnitWarning: every column is known
        write_table(df, path, cfg)
        write_table(bounce_frame(matsuoka=True), tmp_path / "matsuoka.parquet", cfg)
    assert column_units(pq.read_schema(tmp_path / "matsuoka.parquet"))["tau"] == "s"
    schema = pq.read_schema(path)
    units = column_units(schema)
    assert units["apex"] == "m" and units["v_b"] == "m/s" and units["omega"] == "rad/s" and units["t"] == "s"
    assert units["gain"] == "1" and units["phase"] == "rad"
    assert set(units) == {f.name for f in schema if is_physical(f.name, f.type)}
    assert schema.field("apex").metadata[b"description"] == UNITS["apex"][1].encode()
    assert schema.field("k").metadata == {b"description": NON_PHYSICAL["k"].encode()}  # a label: no unit
    assert schema.field("run_id").metadata is None


def test_units_change_no_data(cfg, tmp_path):
    df = bounce_frame()
    path = tmp_path / "bounces.parquet"
    write_table(df, path, cfg)
    back, _ = read_table(path)
    pd.testing.assert_frame_equal(back, df)
    written = pq.read_table(path)
    plain = pa.Table.from_pandas(df, preserve_index=False)
    assert [(f.name, f.type) for f in written.schema] == [(f.name, f.type) for f in plain.schema]
    assert written.equals(plain.replace_schema_metadata(written.schema.metadata), check_metadata=False)


def test_a_physical_column_without_a_unit_warns(cfg, tmp_path):
    df = pd.DataFrame({"apex": [0.5], "mystery": [1.0], "flag": [True], "note": ["x"]})
    with pytest.warns(MissingUnitWarning, match="mystery"):
        write_table(df, tmp_path / "a.parquet", cfg)
    assert (tmp_path / "a.parquet").is_file()  # written all the same
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_table(df, tmp_path / "b.parquet", cfg, units={"mystery": ("N/m", "a stiffness")})
    field = pq.read_schema(tmp_path / "b.parquet").field("mystery")
    assert field.metadata == {b"unit": b"N/m", b"description": b"a stiffness"}


def test_units_are_reproducible(cfg, tmp_path):
    write_table(bounce_frame(), tmp_path / "a.parquet", cfg)
    write_table(bounce_frame(), tmp_path / "b.parquet", cfg)
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()


def test_inspect_shows_the_units(cfg, tmp_path):
    path = tmp_path / "t.parquet"
    write_table(pd.DataFrame({"run_id": ["a"], "k": [0], "apex": [0.5], "ev0_abs": [0.9]}), path, cfg)
    info = inspect(path)
    assert info["columns"] == ["run_id", "k", "apex [m]", "ev0_abs [1]"]
    assert info["units"] == {"apex": "m", "ev0_abs": "1"}
