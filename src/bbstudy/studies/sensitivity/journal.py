"""Optuna's journal file, guarded: damage found before Optuna reads it, never appended
to, a damaged tail moved aside on request; and which processes use the journal.

Damage
    Optuna replays the journal line by line and either crashes on a damaged line
    (``UnicodeDecodeError``, ``JSONDecodeError``, ``AssertionError: Should not reach.``)
    or, for a last line cut mid-way (a full disk, a crash while writing), skips it and
    appends the next operation to it, which makes the damage permanent.
    :func:`check_journal` reads every line first: UTF-8, a line break at its end, a JSON
    object, a known operation with its fields, and that Optuna's replay accepts it
    (:class:`JournalDamaged` says where and what). :class:`GuardedJournalBackend`
    refuses to append to a file that does not end with a line break.
    :func:`move_damaged_tail` keeps the intact lines and moves the rest aside, to
    ``<journal>.damaged-<n>``.

Processes
    The journal has no heartbeat. Every process that runs trials on it holds a shared
    ``flock`` on the journal file itself (:class:`JournalUse`) for as long as it may
    have a trial running; the kernel releases it when the process dies, however it
    dies (``kill -9`` included). A process that can take the lock exclusively knows
    that no other process uses the journal, so every trial still ``RUNNING`` belongs to
    a dead one (:meth:`JournalUse.when_alone`). On a file system without ``flock``
    nothing is known (:attr:`JournalUse.supported` is False).
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import json
import os
import time
from collections.abc import Callable, Generator, Iterator
from pathlib import Path
from typing import Any, Self, TypeVar

import optuna
from optuna.storages.journal import BaseJournalBackend, JournalFileBackend, JournalFileSymlinkLock
from optuna.trial import TrialState

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows: no flock, nothing is known about other processes
    fcntl = None  # type: ignore[assignment]  # the module's name holds None where there is none

_T = TypeVar("_T")

#: the file a damaged tail is moved to: ``<journal>.damaged-<n>``, n = 1, 2, ...
DAMAGED_SUFFIX = ".damaged-"
#: Optuna's lock beside the journal while a process appends (``JournalFileSymlinkLock``)
OPTUNA_LOCK_SUFFIX = ".lock"
#: an Optuna lock that stays this long [s] with no bbstudy process on the journal was
#: left by a killed writer (Optuna itself waits 30 s before it breaks one)
STALE_OPTUNA_LOCK = 2.0
#: how long a cut-off last line may be a write still under way [s] before it is damage
_WRITE_SETTLE = 1.0

# Optuna's journal operations (optuna.storages.journal._storage.JournalOperation, a
# private enum) and the fields each needs: name, then (field, types) pairs
_NUMBER = (int, float)
_OPERATIONS: dict[int, tuple[str, tuple[tuple[str, tuple], ...]]] = {
    0: ("CREATE_STUDY", (("study_name", (str,)), ("directions", (list,)))),
    1: ("DELETE_STUDY", (("study_id", (int,)),)),
    2: ("SET_STUDY_USER_ATTR", (("study_id", (int,)), ("user_attr", (dict,)))),
    3: ("SET_STUDY_SYSTEM_ATTR", (("study_id", (int,)), ("system_attr", (dict,)))),
    4: ("CREATE_TRIAL", (("study_id", (int,)), ("datetime_start", (str, type(None))))),
    5: (
        "SET_TRIAL_PARAM",
        (("trial_id", (int,)), ("param_name", (str,)), ("param_value_internal", _NUMBER), ("distribution", (str,))),
    ),
    6: ("SET_TRIAL_STATE_VALUES", (("trial_id", (int,)), ("state", (int,)), ("values", (list, type(None))))),
    7: ("SET_TRIAL_INTERMEDIATE_VALUE", (("trial_id", (int,)), ("step", (int,)), ("intermediate_value", _NUMBER))),
    8: ("SET_TRIAL_USER_ATTR", (("trial_id", (int,)), ("user_attr", (dict,)))),
    9: ("SET_TRIAL_SYSTEM_ATTR", (("trial_id", (int,)), ("system_attr", (dict,)))),
    10: ("DISCARD_TRIALS", ()),  # written by Rustuna only; Optuna skips it
}
_STATES = {s.value for s in TrialState}


class JournalDamaged(ValueError):
    """A journal file Optuna cannot replay as it is.

    ``line`` is the first damaged line (1-based), ``reason`` what is wrong with it;
    ``intact_lines`` and ``intact_bytes`` the complete, valid lines before it, which
    :func:`move_damaged_tail` keeps. ``str()`` is one line naming the path.
    """

    def __init__(self, path, line: int, total_lines: int, reason: str, intact_bytes: int):
        self.path = Path(path)
        self.line = int(line)
        self.total_lines = int(total_lines)
        self.reason = str(reason)
        self.intact_lines = self.line - 1
        self.intact_bytes = int(intact_bytes)
        super().__init__(f"journal {self.path}: {self.what()}")

    def what(self) -> str:
        """What is wrong, without the path: ``line 7 of 9 is not JSON (...)``."""
        return f"line {self.line} of {self.total_lines} {self.reason}"


def _op_name(log: dict) -> str:
    op = log.get("op_code")
    return _OPERATIONS[op][0] if op in _OPERATIONS else "?"


def _check_log(log: Any) -> str | None:
    """What is wrong with one decoded journal line (None: nothing)."""
    if not isinstance(log, dict):
        return f"is a JSON {type(log).__name__}, not an operation (a JSON object)"
    op = log.get("op_code")
    if isinstance(op, bool) or not isinstance(op, int) or op not in _OPERATIONS:
        return f"has an unknown operation (op_code {op!r}; Optuna's are 0 to {max(_OPERATIONS)})"
    name, fields = _OPERATIONS[op]
    if not isinstance(log.get("worker_id"), str):
        return f"({name}) has no worker_id string"
    for field, types in fields:
        if field not in log:
            return f"({name}) has no {field!r}"
        value = log[field]
        if (isinstance(value, bool) and bool not in types) or not isinstance(value, types):
            return f"({name}) has {field} = {_short(value)}, expected {' or '.join(t.__name__ for t in types)}"
    state = log.get("state")
    if op in (4, 6) and state is not None and (isinstance(state, bool) or state not in _STATES):
        return f"({name}) has an unknown trial state {_short(state)}"
    if op == 6 and state is not None:
        needed = "datetime_start" if state == TrialState.RUNNING.value else None
        needed = "datetime_complete" if TrialState(state).is_finished() else needed
        if needed and not isinstance(log.get(needed), str):
            return f"({name}) has no {needed!r} string"
    return None


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class _Replay(BaseJournalBackend):
    """Decoded lines for Optuna's replay (read only), remembering which one it is at."""

    def __init__(self, logs: list):
        self.logs = logs
        self.at = 0

    def read_logs(self, log_number_from: int) -> Iterator[dict]:
        for number in range(log_number_from, len(self.logs)):
            self.at = number
            yield self.logs[number]

    def append_logs(self, logs) -> None:  # pragma: no cover - a replay never writes
        raise RuntimeError("the replay of a journal check never writes")


def _scan(path: Path, data: bytes) -> JournalDamaged | None:
    lines = data.split(b"\n")
    complete = lines[:-1]  # the last element: after the last line break (b"" if the file ends with one)
    total = len(complete) + (lines[-1] != b"")
    logs, offset = [], 0
    for number, raw in enumerate(lines, start=1):
        if number > len(complete) and raw == b"":
            break
        reason = None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            reason = f"is not UTF-8 text (byte 0x{raw[exc.start]:02x} at column {exc.start + 1})"
        else:
            if not text.strip():
                reason = "is empty"
            else:
                try:
                    log = json.loads(text)
                except json.JSONDecodeError as exc:
                    reason = f"is not JSON ({exc.msg}, column {exc.colno})"
                else:
                    reason = _check_log(log)
        if number > len(complete):  # no line break after it: cut off while it was written
            cut = "the file ends inside it, without a line break"
            reason = f"{reason}, and {cut}" if reason else f"is cut off ({cut})"
        if reason is not None:
            return JournalDamaged(path, number, total, reason, offset)
        logs.append(log)
        offset += len(raw) + 1
    # what Optuna's replay itself rejects (a distribution, a date, a parameter, ...)
    replay = _Replay(logs)
    try:
        optuna.storages.JournalStorage(replay)
    except Exception as exc:  # noqa: BLE001 - any failure of the replay is damage at that line
        message = " ".join(str(exc).split())[:120]
        log = logs[replay.at]
        reason = f"({_op_name(log)}) is not a valid operation for Optuna ({type(exc).__name__}: {message})"
        start = sum(len(lines[i]) + 1 for i in range(replay.at))
        return JournalDamaged(path, replay.at + 1, total, reason, start)
    return None


def check_journal(path) -> JournalDamaged | None:
    """The damage of the journal at ``path`` (None: intact, or no file yet).

    A last line without its line break may be a write of a live process under way:
    it counts as damage only if the file stays so for :data:`_WRITE_SETTLE` seconds.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return None
    damage = _scan(path, data)
    deadline = time.monotonic() + _WRITE_SETTLE
    while damage is not None and damage.line == damage.total_lines and not data.endswith(b"\n"):
        if time.monotonic() > deadline:
            break
        time.sleep(0.05)
        again = path.read_bytes()
        if again != data:
            data, damage = again, _scan(path, again)
    return damage


def _free_damaged_name(path: Path) -> Path:
    n = 1
    while True:
        candidate = path.with_name(f"{path.name}{DAMAGED_SUFFIX}{n}")
        if not candidate.exists():
            return candidate
        n += 1


@dataclasses.dataclass(frozen=True)
class MovedTail:
    """What :func:`move_damaged_tail` did."""

    damage: JournalDamaged
    moved_to: Path
    moved_bytes: int

    def describe(self) -> str:
        """One line: what was wrong, what was kept, where the rest went."""
        d = self.damage
        return (
            f"journal {d.path}: {d.what()}; kept the {d.intact_lines} intact line(s) before it and moved the "
            f"rest ({self.moved_bytes} bytes) to {self.moved_to}"
        )


def move_damaged_tail(path) -> MovedTail | None:
    """Keep the intact lines of a damaged journal and move the rest to ``<journal>.damaged-<n>``.

    Only while no other process uses the journal (else :class:`JournalInUse`). The tail
    is written (and synced) to the first free ``.damaged-<n>`` before the journal is cut
    to its intact lines, so no byte is lost even if this is interrupted. None when the
    journal is intact (nothing is changed).
    """
    path = Path(path)
    if check_journal(path) is None:
        return None

    def move() -> MovedTail | None:
        damage = check_journal(path)  # again, alone: no write under way
        if damage is None:
            return None
        data = path.read_bytes()
        tail = data[damage.intact_bytes :]
        target = _free_damaged_name(path)
        with target.open("xb") as fh:  # exclusive: never over an earlier one
            fh.write(tail)
            fh.flush()
            os.fsync(fh.fileno())
        with path.open("r+b") as fh:
            fh.truncate(damage.intact_bytes)
            fh.flush()
            os.fsync(fh.fileno())
        return MovedTail(damage, target, len(tail))

    with JournalUse(path) as use:
        if not use.supported:
            return move()
        done = use.when_alone(lambda: (move(),))
    if done is None:
        raise JournalInUse(path)
    return done[0]


class JournalInUse(RuntimeError):
    """The journal cannot be repaired: other processes are running trials on it."""

    def __init__(self, path):
        self.path = Path(path)
        super().__init__(f"journal {self.path}: other processes are running trials on it; stop them first")


class GuardedJournalBackend(JournalFileBackend):
    """Optuna's journal file backend that never appends to a broken last line.

    Optuna's own appends after a last line cut off without its line break, gluing the
    new operation to it; this one raises :class:`JournalDamaged` instead (checked under
    Optuna's lock, so no write of another process is under way).
    """

    def __init__(self, file_path: str):
        # absolute: Optuna's lock is a symbolic link to this path, which a relative path
        # leaves dangling (in another folder), and Optuna then never breaks a stale lock
        file_path = str(Path(file_path).absolute())
        self._guard_lock = JournalFileSymlinkLock(file_path)
        super().__init__(file_path, lock_obj=self._guard_lock)

    def read_logs(self, log_number_from: int) -> Generator[dict[str, Any], None, None]:
        """Optuna's reading; a line damaged while the study runs raises :class:`JournalDamaged`."""
        try:
            yield from super().read_logs(log_number_from)
        except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError, "Invalid log format."
            damage = _scan(Path(self._file_path), Path(self._file_path).read_bytes())
            if damage is None:  # pragma: no cover - Optuna's reason only
                raise
            raise damage from exc

    def append_logs(self, logs: list[dict[str, Any]]) -> None:
        self._guard_lock.acquire()
        try:
            with open(self._file_path, "ab+") as fh:  # noqa: PTH123 - the same open as Optuna's
                end = fh.seek(0, os.SEEK_END)
                if end:
                    fh.seek(end - 1)
                    if fh.read(1) != b"\n":
                        damage = _scan(Path(self._file_path), Path(self._file_path).read_bytes())
                        if damage is None:  # pragma: no cover - a file not ending in a line break is damaged
                            damage = JournalDamaged(self._file_path, 1, 1, "ends without a line break", 0)
                        raise damage
                text = "\n".join(json.dumps(log, separators=(",", ":")) for log in logs) + "\n"
                fh.write(text.encode("utf-8"))
                fh.flush()
                os.fsync(fh.fileno())
        finally:
            self._guard_lock.release()


class JournalUse:
    """This process's shared ``flock`` on a journal file: held while it may run trials.

    ``supported`` is False where the file system has no ``flock`` (then nothing is known
    about other processes). :meth:`close` releases it (also on exit, however the
    process ends).
    """

    def __init__(self, path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd: int | None = os.open(self.path, os.O_RDONLY | os.O_CREAT, 0o644)
        self.supported = fcntl is not None
        if self.supported:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_SH)
            except OSError as exc:
                if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL):
                    self.close()
                    raise
                self.supported = False

    def when_alone(self, action: Callable[[], _T]) -> _T | None:
        """``action()`` if no other process holds the journal (None, not run, otherwise).

        The shared lock is dropped, an exclusive one tried without waiting and, held,
        ``action`` runs; then the shared lock is taken again. Call it while this process
        has no trial running (between trials or before any): a check of another process
        may see this one without its lock for a moment.
        """
        if not self.supported or self._fd is None:
            return None
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        try:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return None
            return action()
        finally:
            fcntl.flock(self._fd, fcntl.LOCK_SH)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def break_stale_optuna_lock(path) -> bool:
    """Remove Optuna's append lock beside the journal if a killed writer left it.

    Only while no other bbstudy process uses the journal (inside
    :meth:`JournalUse.when_alone`), so only a foreign writer could hold the lock, for the
    milliseconds of one append: a lock still there, unchanged, after
    :data:`STALE_OPTUNA_LOCK` seconds is removed (Optuna waits 30 s, and forever when the
    lock's link dangles). True if one was removed.
    """
    lock = Path(f"{path}{OPTUNA_LOCK_SUFFIX}")
    deadline = time.monotonic() + STALE_OPTUNA_LOCK
    seen = None
    while True:
        try:
            stat = lock.lstat()
        except FileNotFoundError:
            return False
        now = (stat.st_ino, stat.st_mtime_ns)
        if seen is not None and now != seen:  # a new lock: a live writer
            return False
        seen = now
        if time.monotonic() >= deadline or time.time() - stat.st_mtime >= STALE_OPTUNA_LOCK:
            break
        time.sleep(0.1)
    with contextlib.suppress(RuntimeError):  # released by someone else meanwhile
        JournalFileSymlinkLock(str(path)).release()
        return True
    return False
