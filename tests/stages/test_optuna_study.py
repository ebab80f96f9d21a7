"""The sensitivity study's stage helpers the command line calls: the storage checked before
anything runs, a database fault in one line, and the summary it prints."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from bbstudy.config import ConfigError, validate_config
from bbstudy.stages import optuna_study
from bbstudy.studies.sensitivity import JOURNAL_FILE, StorageSpec


@pytest.fixture(scope="module")
def cfg(default_config):
    return validate_config(default_config)


def test_the_journal_file_is_the_default_storage(cfg, tmp_path):
    spec, moved = optuna_study.sensitivity_storage(cfg, None, tmp_path)
    assert (spec.kind, spec.location, moved) == ("journal", str(tmp_path / JOURNAL_FILE), None)


@pytest.mark.parametrize(
    ("storage", "resume", "key", "words"),
    [
        ("mysql://u:pw-t3st-9f2@h/db", False, "--storage", "unsupported scheme"),
        ("not a url", False, "--storage", "is not a database URL"),
        # refused before any connection is tried
        ("postgresql://u:pw-t3st-9f2@nosuchhost/db", True, "--resume", "applies to the journal file only"),
    ],
)
def test_a_bad_storage_is_one_config_error_without_the_password(cfg, tmp_path, storage, resume, key, words):
    with pytest.raises(ConfigError) as caught:
        optuna_study.sensitivity_storage(cfg, storage, tmp_path, resume=resume)
    assert caught.value.key == key and words in str(caught.value)
    assert "pw-t3st-9f2" not in str(caught.value)


def test_a_damaged_journal_is_refused_or_resumed(cfg, tmp_path):
    journal = tmp_path / JOURNAL_FILE
    journal.write_bytes(b'{"op_code": 0, "worker_id": "w", "study_name": "s"')  # cut mid-line
    with pytest.raises(ConfigError) as caught:
        optuna_study.sensitivity_storage(cfg, None, tmp_path)
    assert caught.value.key == "journal" and optuna_study.RESUME_HINT in str(caught.value)
    assert journal.read_bytes().startswith(b'{"op_code"')  # left as it was
    _, moved = optuna_study.sensitivity_storage(cfg, None, tmp_path, resume=True)
    assert moved is not None and "damaged" in moved
    assert not journal.exists() or journal.stat().st_size == 0


class _DriverError(Exception):
    pass


def test_only_a_database_error_on_the_database_is_a_fault():
    rdb = StorageSpec("rdb", "postgresql://u:pw-t3st-9f2@h/db")
    journal = StorageSpec("journal", "journal.log")
    _DriverError.__module__ = "sqlalchemy.exc"
    line = optuna_study.database_fault(rdb, _DriverError("server closed the connection"))
    assert line == (
        "--storage: the database was lost (_DriverError: server closed the connection); "
        + optuna_study.database_hint(rdb)
    )
    assert optuna_study.database_fault(journal, _DriverError("x")) is None
    assert optuna_study.database_fault(rdb, ValueError("a bug")) is None
    # Optuna's trial loop raises UnboundLocalError from its finally, the lost database
    # its context: the database's error is found along the chain
    loop_error = UnboundLocalError("cannot access local variable 'updated_state'")
    loop_error.__context__ = _DriverError("terminating connection due to administrator command")
    line = optuna_study.database_fault(rdb, loop_error)
    assert line is not None and "the database was lost (_DriverError: terminating connection" in line
    bug = ValueError("a bug")
    bug.__context__ = ValueError("another")
    assert optuna_study.database_fault(rdb, bug) is None


def _report(**more):
    study = SimpleNamespace(
        study=0, study_name="s0", total=3, complete=2, failed=0, running=1, failed_running=[], retried=0, beyond=0
    )
    base = {"storage": "journal", "studies": [study], "evaluated": 2, "seconds": 1.0, "trials_per_second": 2.0}
    base["objective_ms"] = 5.0
    return SimpleNamespace(**(base | more))


@pytest.mark.parametrize(("lock_supported", "words"), [(True, "by the first run"), (False, "--fail-running")])
def test_an_unexported_run_says_why_and_what_to_do(lock_supported, words):
    report = _report(running=1, lock_supported=lock_supported)
    lines = optuna_study.sensitivity_summary(report, None, spec=StorageSpec("journal", "j.log"), trials=3, workers=2)
    assert lines[0] == "storage: journal, 1 studies"
    assert "trials: 3 of 3 (2 complete, 0 failed, 1 running)" in lines[2]
    assert lines[-1].startswith("not exported: 1 trial(s) still running") and words in lines[-1]
    rdb = optuna_study.sensitivity_summary(
        report, None, spec=StorageSpec("rdb", "postgresql://h/db", grace_period=77), trials=3, workers=1
    )
    assert "heartbeat for 77 s" in rdb[-1]
