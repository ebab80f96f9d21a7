"""A job on a full disk: one line naming the file and what ran out, the traceback in the
rule's log (bbstudy.workflow.rule_log.logged, the one stage script's wrapper)."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tmpfs import mounted_tmpfs  # tests/tmpfs.py


@pytest.fixture
def full_disk(tmp_path):
    """A 256 KiB tmpfs, filled up."""
    with mounted_tmpfs(tmp_path / "disk", "size=256k") as mount:
        with (mount / "filler").open("wb") as fh, contextlib.suppress(OSError):
            fh.write(b"\0" * (512 * 1024))
        yield mount


def test_a_job_on_a_full_disk_says_so_in_one_line(full_disk, tmp_path, capsys):
    """A stage writing a table onto a full device: one line on stderr naming the file and
    what ran out, the traceback in the rule's log, exit 1, no file left half-written."""
    import pandas as pd

    from bbstudy.io.tables import write_table
    from bbstudy.workflow.rule_log import logged

    target = full_disk / "fig3" / "map.parquet"
    target.parent.mkdir()
    log = tmp_path / "job.log"
    big = pd.DataFrame({"x": range(200_000)})
    with pytest.raises(SystemExit) as exited, logged(str(log)):
        write_table(big, target, {"bbstudy.test": "1"})
    assert exited.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"bbstudy: error: {target}: No space left on device"), err
    assert "the outputs written before are intact: free space there and rerun" in err[0]
    assert "Traceback" in log.read_text()
    assert not target.exists() and [p.name for p in target.parent.iterdir()] == []


def test_another_error_of_a_job_keeps_its_traceback(tmp_path, capsys):
    from bbstudy.workflow.rule_log import logged

    with pytest.raises(ZeroDivisionError), logged(str(tmp_path / "job.log")):
        1 / 0  # noqa: B018
    assert "Traceback" in capsys.readouterr().err
