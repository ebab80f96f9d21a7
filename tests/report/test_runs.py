"""The run index (``bbstudy runs``): one row per run folder, from the runs' own files."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from bbstudy.config import load_config
from bbstudy.io.paths import OUTPUTS
from bbstudy.io.tables import write_table
from bbstudy.report.runs import RUN_COLUMNS, run_index

BBSTUDY = Path(sys.executable).with_name("bbstudy")


def _claims(verdicts):
    return pd.DataFrame({"claim": [f"C{i + 1}" for i in range(len(verdicts))], "verdict": verdicts})


def _make_run(results: Path, name: str, cfg: dict, verdicts=None, report=True, stamp=1_000_000.0):
    run = results / name
    cfg = {**cfg, "run": name}
    table = run / OUTPUTS["eigen_sweep"]
    table.parent.mkdir(parents=True)
    write_table(pd.DataFrame({"x": [1.0, 2.0]}), table, cfg)
    files = [table]
    if verdicts is not None:
        claims = run / OUTPUTS["claims_table"]
        claims.parent.mkdir(parents=True)
        write_table(_claims(verdicts), claims, cfg)
        files.append(claims)
    if report:
        (run / OUTPUTS["report"]).write_text("# report\n")
        files.append(run / OUTPUTS["report"])
    for i, f in enumerate(files):  # the report written last, as the DAG does
        os.utime(f, (stamp + i, stamp + i))
    return run


@pytest.fixture
def base():
    return load_config()


def test_one_row_per_run_with_its_state(tmp_path, base):
    other = copy.deepcopy(base)
    other["impact"]["contact_time"] = 0.02
    _make_run(tmp_path, "default", base, ["reproduced", "not_reproduced"])
    _make_run(tmp_path, "tc20", other, ["reproduced", "partly"])
    _make_run(tmp_path, "half", base, verdicts=None, report=False)
    (tmp_path / "symbolic").mkdir()  # the shared cache, not a run
    (tmp_path / "symbolic" / "current.json").write_text("{}")
    index = run_index(tmp_path, base)
    assert list(index.columns) == [*RUN_COLUMNS, "C1", "C2"]
    assert list(index.run) == ["default", "half", "tc20"]
    rows = index.set_index("run")
    assert rows.loc["default", "differs_from_base"] == [] and rows.loc["tc20", "differs_from_base"] == [
        "impact.contact_time"
    ]
    assert list(rows.complete) == [True, False, True]  # half: no report
    assert rows.loc["tc20", "C2"] == "partly" and rows.loc["half", "C1"] == ""
    assert len(rows.loc["default", "config_hash"]) == 12
    assert rows.loc["default", "when"] == "1970-01-12 13:46:42 UTC"  # the newest output's time (the report)


def test_an_output_newer_than_the_report_means_incomplete(tmp_path, base):
    run = _make_run(tmp_path, "default", base, ["reproduced"])
    table = run / OUTPUTS["eigen_sweep"]
    os.utime(table, (2_000_000.0, 2_000_000.0))  # a stage rerun after the report, then stopped
    assert not run_index(tmp_path, base).complete.iloc[0]


def test_a_run_without_readable_tables_is_listed_without_provenance(tmp_path, base):
    run = tmp_path / "broken"
    (run / "eigen").mkdir(parents=True)
    (run / OUTPUTS["eigen_sweep"]).write_bytes(b"not parquet")
    row = run_index(tmp_path, base).iloc[0]
    assert row.run == "broken" and row.differs_from_base is None and row.config_hash == ""


def test_no_results_folder_no_runs(tmp_path, base):
    assert run_index(tmp_path / "missing", base).empty


@pytest.mark.cli
def test_cli_runs_json_and_compare_take_the_index(tmp_path, base):
    _make_run(tmp_path / "results", "default", base, ["reproduced"])
    done = subprocess.run(
        [str(BBSTUDY), "runs", "--json", "--results", "results"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    (row,) = json.loads(done.stdout)
    assert row["run"] == "default" and row["C1"] == "reproduced" and row["complete"] is True
    text = subprocess.run([str(BBSTUDY), "runs"], cwd=tmp_path, capture_output=True, text=True, check=False)
    assert text.returncode == 0 and "default" in text.stdout and " yes" in text.stdout
    bad = subprocess.run(
        [str(BBSTUDY), "compare", "default", "nosuch"], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert "RUN = 'nosuch': is not a run under results (runs: default" in bad.stderr


def test_an_unreadable_run_folder_is_named_not_dropped(tmp_path, base, monkeypatch):
    """A folder the OS refuses to list (simulated: the tests run as root, who reads any
    folder) is no row, and the index names it with the OS's reason."""
    _make_run(tmp_path, "good", base, ["reproduced"])
    (tmp_path / "locked").mkdir()
    real = os.scandir

    def scandir(path="."):
        if Path(path).name == "locked":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(os, "scandir", scandir)
    index = run_index(tmp_path, base)
    assert list(index.run) == ["good"]
    assert index.attrs["unreadable"] == [((tmp_path / "locked").as_posix(), "Permission denied")]


@pytest.mark.cli
@pytest.mark.parametrize(("given", "allowed"), [("nosuch", "no such folder"), ("a_file", "is a file, not a folder")])
@pytest.mark.parametrize("command", [["runs"], ["compare", "a", "b"]])
def test_a_results_folder_that_is_not_one_is_one_line(tmp_path, given, allowed, command):
    (tmp_path / "a_file").write_text("x")
    done = subprocess.run(
        [str(BBSTUDY), *command, "--results", given], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert f"--results = '{given}': {allowed}" in done.stderr
