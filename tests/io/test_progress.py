"""Progress of the long loops (bbstudy.io.progress): lines with an ETA off a terminal, the
rule's log inside a Snakemake job, nothing with --quiet."""

from __future__ import annotations

import itertools
import logging
import re

import pytest

from bbstudy.io import progress
from bbstudy.workflow.rule_log import logged

LINE = re.compile(r"^(?P<label>.+): (?P<done>\d+)/(?P<total>\d+) \(\d+%\) \[\d\d:\d\d<(\d\d:\d\d|\?), .+/s\]$")


@pytest.fixture(autouse=True)
def _enabled(monkeypatch):
    monkeypatch.setattr(progress._sink, "enabled", True)  # whatever an in-process CLI call left


def run(label, total, start=0, unit="batch"):
    with progress.progress(label, unit) as update:
        update(start, total)
        for done in range(start + 1, total + 1):
            update(done, total)


def test_off_a_terminal_the_first_and_the_last_line_with_the_eta(capsys):
    run("region shard 0", 200)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2, lines  # 200 updates within LINE_INTERVAL: no line between
    first, last = (LINE.match(line) for line in lines)
    assert first and last, lines
    assert (first["label"], first["done"], first["total"]) == ("region shard 0", "0", "200")
    assert (last["done"], last["total"]) == ("200", "200") and "batch/s" in lines[-1]
    assert "\r" not in capsys.readouterr().err


def test_a_resumed_loop_starts_at_its_work_done(capsys):
    run("sensitivity", 40, start=30, unit="trial")
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("sensitivity: 30/40 (75%) [00:00<?") and lines[-1].startswith("sensitivity: 40/40")


def test_in_a_rule_progress_goes_to_the_log_only(tmp_path, capsys):
    log = tmp_path / "rule.log"
    with logged(str(log)):
        run("matsuoka calibration", 5, unit="trial")
        progress.note("sensitivity: exporting the tables")
    assert capsys.readouterr().err == ""
    text = log.read_text().splitlines()
    assert text[0].startswith("INFO bbstudy.progress: matsuoka calibration: 0/5 (0%)")
    assert text[1].startswith("INFO bbstudy.progress: matsuoka calibration: 5/5 (100%)")
    assert text[2] == "INFO bbstudy.progress: sensitivity: exporting the tables"
    # after the rule's block, stderr again
    assert progress._sink.log is None
    run("after", 1)
    assert capsys.readouterr().err.startswith("after: 0/1")


def test_lines_at_the_interval(capsys, caplog, monkeypatch):
    clock = iter(range(0, 10_000, 4))  # a slow loop: each look at the clock 4 s later
    monkeypatch.setattr("tqdm.std.time", lambda: next(clock))
    with caplog.at_level(logging.INFO, logger=progress.LOGGER), progress.to_log(interval=10.0):
        run("shard", 12)
    lines = [r.getMessage() for r in caplog.records if r.name == progress.LOGGER]
    assert 3 <= len(lines) < 13 and capsys.readouterr().err == "", lines
    assert lines[-1].startswith("shard: 12/12 (100%)")
    elapsed = [60 * int(m) + int(s) for m, s in (re.search(r"\[(\d\d):(\d\d)<", line).groups() for line in lines)]
    assert all(b - a >= 10 for a, b in itertools.pairwise(elapsed[:-1])), lines  # the last one: at the end


def test_quiet_prints_nothing(capsys):
    progress.set_enabled(False)
    assert not progress.enabled()
    run("quiet", 3)
    progress.note("nothing")
    assert capsys.readouterr().err == ""
