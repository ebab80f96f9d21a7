"""The Optuna study recovers from a killed run and from a damaged journal file (issue 13).

* ``kill -9`` of ``bbstudy sensitivity`` in the middle of a trial leaves that trial
  ``RUNNING`` in the journal; a plain rerun fails it, runs its parameters again, reaches
  the budget and writes the tables (the CLI and the Snakemake stage). A trial of a
  process that is still alive is never taken for a lost one.
* A damaged journal (foreign bytes, a line cut off, a partial first line, a JSON line
  that is no operation Optuna knows) is found before Optuna reads it: one line naming
  the file and the damage, exit 2, the file's bytes unchanged (it is never appended to).
  ``--resume`` keeps its intact lines, moves the rest to ``journal.log.damaged-<n>``
  and completes the study.
"""

from __future__ import annotations

import contextlib
import functools
import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from bbstudy import stages as pipeline
from bbstudy.cli import main
from bbstudy.config import load_config
from bbstudy.io.tables import read_table
from bbstudy.studies import sensitivity as sens
from bbstudy.studies.sensitivity.journal import GuardedJournalBackend

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard

JournalFileBackend = optuna.storages.journal.JournalFileBackend

N = 8
# two independent studies in the one journal (sensitivity.studies): each run here runs both
STUDIES = 2
OVERRIDES = ["sensitivity.startup_trials=4", f"sensitivity.studies={STUDIES}"]

# The real command line (bbstudy.cli.main) with an objective that hangs in its n-th trial,
# to be killed there: its trial stays RUNNING.
HANGING_CLI = r"""
import os, sys, time
from bbstudy.cli import main
from bbstudy.studies import sensitivity as sens

real, calls = sens.evaluate_parameters, {"n": 0}

def hang(*a, **k):
    calls["n"] += 1
    if calls["n"] == int(os.environ["HANG_IN"]) + 1:  # call 1 is the worker's warm-up
        print("hanging", flush=True)
        time.sleep(3600)
    return real(*a, **k)

sens.objective.evaluate_parameters = sens.workers.evaluate_parameters = hang
sys.exit(main(sys.argv[1:]))
"""


@pytest.fixture(scope="module")
def cache_dir(symbolic_map):
    return symbolic_map.path.parent


@pytest.fixture(autouse=True)
def small_export(monkeypatch):
    """The in-process runs export small partial-dependence tables and grids (what is tested
    here is the study, not its tables)."""
    monkeypatch.setattr(
        sens, "export_tables", functools.partial(sens.export_tables, points=3, samples=4, grid_points=3)
    )


def cfg():
    return load_config(overrides=list(OVERRIDES))


def args(out_dir, cache_dir, *more):
    return [
        "sensitivity",
        "--trials",
        str(N),
        "--out-dir",
        str(out_dir),
        "--cache",
        str(cache_dir),
        "-q",
        *(f"--set={o}" for o in OVERRIDES),
        *more,
    ]


def start_hanging(out_dir, cache_dir, hang_in=3):
    """``bbstudy sensitivity`` hanging in trial ``hang_in`` (1-based), once it is there."""
    proc = subprocess.Popen(
        [sys.executable, "-c", HANGING_CLI, *args(out_dir, cache_dir)],
        env={**os.environ, "HANG_IN": str(hang_in)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    line = proc.stdout.readline()
    if line.strip() != "hanging":
        proc.kill()
        pytest.fail(f"the hanging run did not hang: {line!r} {proc.communicate(timeout=30)}")
    return proc


def kill(proc):
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL


def journal_trials(out_dir):
    storage = optuna.storages.JournalStorage(JournalFileBackend(str(out_dir / "journal.log")))
    return optuna.load_study(study_name=sens.study_name(cfg()), storage=storage).get_trials()


def retried(trial):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RetryHeartbeatStaleTrialCallback.retried_trial_number(trial)


def parquet_files(folder):
    return sorted(p.name for p in Path(folder).glob("*.parquet"))


def numbers_by_study(table):
    """The trial numbers of each study of a trials table, sorted, in study order."""
    return [sorted(g.number) for _, g in table.groupby("study", sort=True)]


# ------------------------------------------------------------------ a killed run


@pytest.mark.cli
@pytest.mark.slow
def test_a_plain_rerun_after_kill_9_completes_and_writes_the_tables(tmp_path, cache_dir):
    out = tmp_path / "out"
    kill(start_hanging(out, cache_dir, hang_in=3))
    assert [t.state for t in journal_trials(out)] == [TrialState.COMPLETE] * 2 + [TrialState.RUNNING]
    assert not parquet_files(out)
    # the console script, without any option
    done = watched.run(
        [sys.executable, "-m", "bbstudy", *args(out, cache_dir)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert f"trials: {N} of {N} ({N} complete, 0 failed, 0 running)" in done.stdout
    assert "failed and queued again (left running by a killed worker): trials [2]" in done.stdout
    assert "not exported" not in done.stdout
    assert parquet_files(out) == sorted(sens.TABLE_FILES.values())
    table = read_table(out / "trials.parquet")[0]
    assert numbers_by_study(table) == [[0, 1, *range(3, N + 1)], list(range(N))] and set(table.state) == {"COMPLETE"}
    trials = journal_trials(out)
    assert trials[2].state == TrialState.FAIL and retried(trials[3]) == 2 and trials[3].params == trials[2].params


@pytest.mark.slow
def test_a_live_runs_trial_is_never_taken_for_a_lost_one(tmp_path, cache_dir, capsys):
    """Two runs on one journal: the second leaves the first's running trial alone (and
    cannot repair the journal under it); once the first is killed, a rerun completes."""
    out = tmp_path / "out"
    live = start_hanging(out, cache_dir, hang_in=2)
    try:
        assert main(args(out, cache_dir)) == 0
        printed = capsys.readouterr().out
        assert f"trials: {N} of {N} ({N - 1} complete, 0 failed, 1 running)" in printed
        assert "not exported: 1 trial(s) still running in other workers" in printed
        assert "failed and queued again" not in printed
        assert not parquet_files(out)
        assert [t.state for t in journal_trials(out)].count(TrialState.RUNNING) == 1
        assert journal_trials(out)[1].state == TrialState.RUNNING  # the live one's, untouched
        # a damaged journal is not repaired under a live process
        journal = out / "journal.log"
        with journal.open("ab") as fh:
            fh.write(b"not json\n")
        damaged = journal.read_bytes()
        assert main(args(out, cache_dir, "--resume")) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"bbstudy: error: --resume = '{journal}': ")
        assert "held by other running processes" in err
        assert journal.read_bytes() == damaged and not list(out.glob("journal.log.damaged-*"))
    finally:
        kill(live)
    assert main(args(out, cache_dir, "--resume")) == 0
    captured = capsys.readouterr()
    assert "failed and queued again (left running by a killed worker): trials [1]" in captured.out
    assert captured.err.startswith(f"bbstudy: journal {journal}: line ") and captured.err.count("\n") == 1
    assert (out / "journal.log.damaged-1").read_bytes() == b"not json\n"
    table = read_table(out / "trials.parquet")[0]
    assert len(table) == STUDIES * N and set(table.state) == {"COMPLETE"}
    assert 1 not in set(table[table.study == 0].number)  # the live run's study: its trial 1 was retried


@pytest.mark.cli
def test_a_killed_writers_dangling_append_lock_is_broken(tmp_path, cache_dir):
    """A run killed while it appended leaves Optuna's lock (a symbolic link to the
    journal). With a relative journal path the link dangles and Optuna alone spins on it
    for ever; a run that finds no other process on the journal breaks it and completes
    (no wall-time bound: finishing at all is the proof, the timeout the failure)."""
    out = tmp_path / "out"
    out.mkdir()
    lock = out / "journal.log.lock"
    lock.symlink_to("out/journal.log")  # as Optuna links it for --out-dir out
    done = watched.run(
        [sys.executable, "-m", "bbstudy", *args("out", cache_dir)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert not lock.is_symlink() and len(read_table(out / "trials.parquet")[0]) == STUDIES * N


def test_an_old_append_lock_is_broken_at_once_and_a_fresh_one_waits(tmp_path):
    """break_stale_optuna_lock: a lock a minute old goes at once; one that changes while
    it watches belongs to a live writer and stays."""
    from bbstudy.studies.sensitivity.journal import STALE_OPTUNA_LOCK, break_stale_optuna_lock

    journal = tmp_path / "journal.log"
    journal.write_text("")
    lock = tmp_path / "journal.log.lock"
    lock.symlink_to(journal)
    old = time.time() - 60
    os.utime(lock, (old, old), follow_symlinks=False)
    assert break_stale_optuna_lock(journal) is True
    assert not lock.is_symlink()

    lock.symlink_to(journal)  # new, and replaced while watched: a live writer's
    done = threading.Event()

    def live_writer():
        while not done.wait(STALE_OPTUNA_LOCK / 20):
            lock.unlink()
            lock.symlink_to(journal)

    writer = threading.Thread(target=live_writer)
    writer.start()
    try:
        assert break_stale_optuna_lock(journal) is False
    finally:
        done.set()
        writer.join()
    assert lock.is_symlink()


# ------------------------------------------------------------------ a damaged journal


@pytest.fixture(scope="module")
def intact(tmp_path_factory, cache_dir):
    """The bytes of the journal of finished N-trial studies."""
    out = tmp_path_factory.mktemp("intact")
    assert main(args(out, cache_dir)) == 0
    data = (out / "journal.log").read_bytes()
    assert data.endswith(b"\n") and data.count(b"\n") > 3 * N
    return data


@pytest.fixture(scope="module")
def pointer(tmp_path_factory, symbolic_map):
    path = tmp_path_factory.mktemp("pointer") / "pointer.json"
    pipeline.symbolic_jacobian(symbolic_map.path.parent, path)
    return path


def _last_line(data):
    return data.rindex(b"\n", 0, len(data) - 1) + 1


def _cut_in_last_line(data):
    return data[: data.rindex(b"\n", 0, len(data) - 1) + 20]


# name: (the damaged bytes from the intact ones, the start of the damage in them, what the error says)
DAMAGE = {
    "random bytes": (lambda d: b"\x8f\xfe\x00\xc3(garbage\xff\n\x01\x02", lambda d: 0, "line 1 of 2 is not UTF-8 text"),
    "cut mid-line": (
        _cut_in_last_line,
        lambda d: d.rindex(b"\n") + 1,
        "is not JSON (Unterminated string starting at, column 14), and the file ends inside it, without a line break",
    ),
    "cut at its line break": (
        lambda d: d[:-1],
        lambda d: d.rindex(b"\n") + 1,
        "is cut off (the file ends inside it, without a line break)",
    ),
    "partial first line": (
        lambda d: d[25:],
        lambda d: 0,
        "is not JSON (Extra data",
    ),  # the rest cannot be replayed alone
    "unknown operation": (
        lambda d: d + b'{"op_code":99,"worker_id":"w"}\n',
        _last_line,
        "has an unknown operation (op_code 99",
    ),
    "a field of the wrong type": (
        lambda d: d + b'{"op_code":6,"worker_id":"w","trial_id":0,"state":"DONE","values":null}\n',
        _last_line,
        "(SET_TRIAL_STATE_VALUES) has state = 'DONE', expected int",
    ),
    "an operation Optuna rejects": (
        lambda d: d + b'{"op_code":0,"worker_id":"w","study_name":"x","directions":[7]}\n',
        _last_line,
        "(CREATE_STUDY) is not a valid operation for Optuna (ValueError: 7 is not a valid StudyDirection)",
    ),
    "a JSON array": (lambda d: d + b"[1, 2]\n", _last_line, "is a JSON list, not an operation"),
    "an empty line": (
        lambda d: d[:100] + d[100:].replace(b"\n", b"\n\n", 1),
        lambda d: d.index(b"\n\n") + 1,
        "is empty",
    ),
}


@pytest.mark.parametrize("case", list(DAMAGE))
def test_a_damaged_journal_is_one_line_and_left_as_it_is(tmp_path, cache_dir, intact, pointer, capsys, case):
    make, _, says = DAMAGE[case]
    out = tmp_path / "out"
    out.mkdir()
    journal = out / "journal.log"
    damaged = make(intact)
    journal.write_bytes(damaged)
    assert main(args(out, cache_dir)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"bbstudy: error: journal = '{journal}': line "), err
    assert says in err and "--resume" in err
    assert journal.read_bytes() == damaged  # never appended to
    assert sorted(p.name for p in out.iterdir()) == ["journal.log"]
    # the Snakemake stage: the same check, the same file untouched
    stage = {
        "seed": load_config()["seed"],
        "sensitivity": {**load_config()["sensitivity"], "trials": N, "startup_trials": 4},
    }
    with pytest.raises(sens.JournalDamaged, match=r"^journal .*journal\.log: line \d+ of \d+ ") as caught:
        pipeline.sensitivity_study(stage, load_config(), pointer, journal, out / "trials.parquet")
    assert "\n" not in str(caught.value) and says in str(caught.value)
    assert journal.read_bytes() == damaged and not (out / "trials.parquet").exists()


@pytest.mark.parametrize("case", list(DAMAGE))
def test_resume_keeps_the_intact_lines_and_completes(tmp_path, cache_dir, intact, capsys, case):
    make, start, _ = DAMAGE[case]
    out = tmp_path / "out"
    out.mkdir()
    journal = out / "journal.log"
    damaged = make(intact)
    cut = start(damaged)
    journal.write_bytes(damaged)
    assert main(args(out, cache_dir, "--resume")) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"bbstudy: journal {journal}: line "), err
    assert err[0].endswith(f"moved the rest ({len(damaged) - cut} bytes) to {journal}.damaged-1")
    assert (out / "journal.log.damaged-1").read_bytes() == damaged[cut:]
    assert journal.read_bytes().startswith(damaged[:cut])
    assert sens.check_journal(journal) is None
    table = read_table(out / "trials.parquet")[0]
    assert numbers_by_study(table) == [list(range(N))] * STUDIES and set(table.state) == {"COMPLETE"}


def test_resume_moves_each_damage_to_a_new_file_and_leaves_an_intact_journal(tmp_path, cache_dir, intact, capsys):
    out = tmp_path / "out"
    out.mkdir()
    journal = out / "journal.log"
    journal.write_bytes(intact + b"{")
    (out / "journal.log.damaged-1").write_bytes(b"an earlier one")
    assert main(args(out, cache_dir, "--resume")) == 0
    assert capsys.readouterr().err.endswith(f"moved the rest (1 bytes) to {journal}.damaged-2\n")
    assert (out / "journal.log.damaged-1").read_bytes() == b"an earlier one"
    assert (out / "journal.log.damaged-2").read_bytes() == b"{"
    before = journal.read_bytes()
    assert before.startswith(intact)
    assert main(args(out, cache_dir, "--resume")) == 0  # intact: nothing moved, nothing said
    assert journal.read_bytes().startswith(before) and not (out / "journal.log.damaged-3").exists()
    assert capsys.readouterr().err == ""
    assert len(read_table(out / "trials.parquet")[0]) == STUDIES * N


def test_the_journal_is_never_appended_to_after_a_cut_line(tmp_path, intact):
    """Optuna's own backend skips a cut last line and glues its next operation to it; the
    guarded one refuses, however it is reached."""
    cut = _cut_in_last_line(intact)
    plain, guarded = tmp_path / "plain.log", tmp_path / "guarded.log"
    for path in (plain, guarded):
        path.write_bytes(cut)
    with contextlib.suppress(Exception):  # Optuna 5.1: AssertionError: Should not reach.
        optuna.create_study(study_name="other", storage=optuna.storages.JournalStorage(JournalFileBackend(str(plain))))
    assert plain.read_bytes().startswith(cut) and len(plain.read_bytes()) > len(cut)  # the damage made permanent
    storage = optuna.storages.JournalStorage(GuardedJournalBackend(str(guarded)))
    with pytest.raises(sens.JournalDamaged, match="the file ends inside it, without a line break"):
        optuna.create_study(study_name="other", storage=storage)
    assert guarded.read_bytes() == cut


def test_damage_while_the_study_runs_is_reported_not_read(tmp_path, intact):
    path = tmp_path / "journal.log"
    path.write_bytes(intact)
    storage = optuna.storages.JournalStorage(GuardedJournalBackend(str(path)))
    with path.open("ab") as fh:  # another process writes garbage
        fh.write(b"\xff\xfe\n{}\n")
    with pytest.raises(sens.JournalDamaged, match=r"line \d+ of \d+ is not UTF-8 text"):
        storage.get_all_studies()  # Optuna reads what was appended


def test_resume_is_for_the_journal_only(tmp_path, capsys):
    out = tmp_path / "out"
    assert (
        main(["sensitivity", "--resume", "--storage", "postgresql://u:s3cretpw@127.0.0.1:1/db", "--out-dir", str(out)])
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bbstudy: error: --resume = True: applies to the journal file only")
    assert not out.exists()
