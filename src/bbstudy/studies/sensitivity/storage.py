"""Where a sensitivity study lives: Optuna's journal file or an RDB (PostgreSQL), with
the claim lock that keeps the trial budget exact across workers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
from collections.abc import Mapping
from pathlib import Path

import optuna
from optuna.storages.journal import JournalFileBackend
from optuna.trial import TrialState

from bbstudy.io.paths import OUTPUTS
from bbstudy.io.provenance import mask_url_password
from bbstudy.studies.sensitivity.space import make_sampler, study_name, study_slice

# sqlalchemy is imported only where an RDB storage needs it (about 0.2 s; the journal
# file storage never does).

#: the journal file's name in the output directory
JOURNAL_FILE = Path(OUTPUTS["sensitivity_journal"]).name

_RDB_SCHEMES = ("postgresql", "postgresql+psycopg2")
#: PostgreSQL advisory-lock key under which workers open (and set up) a storage
_INIT_LOCK_KEY = int.from_bytes(hashlib.sha256(b"bbstudy-optuna-storage-init").digest()[:8], "big", signed=True)


class StorageError(ValueError):
    """A storage URL that cannot be used; the message never holds the password."""


@dataclasses.dataclass(frozen=True)
class StorageSpec:
    """Where a study lives: ``kind`` ``journal`` (a file path) or ``rdb`` (a URL).

    ``str()`` and ``repr()`` mask the URL's password.
    """

    kind: str
    location: str

    def describe(self) -> str:
        """The location with any URL password masked."""
        return mask_url_password(self.location)

    def __str__(self) -> str:
        return self.describe()

    def __repr__(self) -> str:
        return f"StorageSpec(kind={self.kind!r}, location={self.describe()!r})"


def parse_storage(url: str | None, out_dir) -> StorageSpec:
    """The storage of a run: the journal file in ``out_dir`` or the RDB at ``url``.

    Raises
    ------
    StorageError
        A URL that is not ``postgresql://[user[:password]@]host[:port]/database``
        (the message never contains the password).
    """
    if url is None:
        return StorageSpec("journal", str(Path(out_dir) / JOURNAL_FILE))
    # sqlalchemy (here and below) only on the PostgreSQL path: optional for journal users, ~0.2 s to import
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except Exception:  # noqa: BLE001 - any parse failure is the same bad input
        raise StorageError("is not a database URL; expected postgresql://user:password@host[:port]/database") from None
    if parsed.drivername not in _RDB_SCHEMES:
        raise StorageError(
            f"unsupported scheme {parsed.drivername!r}; expected postgresql://user:password@host[:port]/"
            "database (without --storage, the journal file in --out-dir)"
        )
    if not parsed.database:
        raise StorageError("names no database; expected postgresql://user:password@host[:port]/database")
    return StorageSpec("rdb", url)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return mask_url_password(f"{type(exc).__name__}: {text[0] if text else ''}".strip())


class _Backend:
    """An opened storage with its claim lock and a fresh trial count."""

    def __init__(self, spec: StorageSpec, name: str):
        self.spec = spec
        self.name = name
        if spec.kind == "journal":
            path = Path(spec.location)
            path.parent.mkdir(parents=True, exist_ok=True)
            self.path = path
            self.storage = optuna.storages.JournalStorage(JournalFileBackend(str(path)))
            self._lock_file = None
        elif spec.kind == "rdb":
            try:
                self.storage = self._open_rdb(spec.location)
            except Exception as exc:  # noqa: BLE001 - connection, authentication, permissions
                raise StorageError(f"cannot open the storage ({_one_line(exc)})") from None
            self._lock_key = int.from_bytes(
                hashlib.sha256(f"bbstudy-claim:{name}".encode()).digest()[:8], "big", signed=True
            )
            self._conn = None
        else:
            raise ValueError(f"storage kind {spec.kind!r}")

    @staticmethod
    def _open_rdb(url):
        """``RDBStorage(url)`` under a database-wide advisory lock.

        Opening an RDBStorage creates Optuna's tables and its version row when they are
        missing; two workers doing that at once on a fresh database collide
        (``duplicate key value violates unique constraint``), so they take turns.
        """
        from sqlalchemy import create_engine, text
        from sqlalchemy.pool import NullPool

        engine = create_engine(url, poolclass=NullPool)
        try:
            with engine.connect() as conn:
                conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": _INIT_LOCK_KEY})
                conn.commit()
                try:
                    return optuna.storages.RDBStorage(url)
                finally:
                    conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": _INIT_LOCK_KEY})
                    conn.commit()
        finally:
            engine.dispose()

    @contextlib.contextmanager
    def claim(self):
        """Exclusive, across processes and machines, for counting and creating a trial."""
        if self.spec.kind == "journal":
            with self.path.open("ab") as fh:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
                try:
                    yield
                finally:
                    fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
        else:
            from sqlalchemy import text

            if self._conn is None:
                self._conn = self.storage.engine.connect()
            self._conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": self._lock_key})
            self._conn.commit()
            try:
                yield
            finally:
                self._conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": self._lock_key})
                self._conn.commit()

    def study_id(self) -> int:
        return self.storage.get_study_id_from_name(self.name)

    def n_trials(self, study_id: int, finished_only: bool = False) -> int:
        """Trials of the study in the storage now (all states, or finished only)."""
        if self.spec.kind == "rdb":
            from optuna.storages._rdb import models
            from sqlalchemy import func, select

            T = models.TrialModel
            q = select(func.count(T.trial_id)).where(T.study_id == study_id)
            if finished_only:
                q = q.where(T.state.in_([TrialState.COMPLETE, TrialState.FAIL, TrialState.PRUNED]))
            conn = self._conn if self._conn is not None else None
            if conn is None:
                with self.storage.engine.connect() as c:
                    return int(c.execute(q).scalar())
            n = int(conn.execute(q).scalar())
            conn.commit()
            return n
        states = (TrialState.COMPLETE, TrialState.FAIL, TrialState.PRUNED) if finished_only else None
        return len(self.storage.get_all_trials(study_id, deepcopy=False, states=states))

    def close(self):
        if self.spec.kind == "rdb":
            if self._conn is not None:
                self._conn.close()
                self._conn = None
            with contextlib.suppress(Exception):
                self.storage.remove_session()
            with contextlib.suppress(Exception):
                self.storage.engine.dispose()


def open_backend(spec: StorageSpec, name: str) -> _Backend:
    """Open (and for an RDB, connect to and set up) a storage; :class:`StorageError` if not."""
    return _Backend(spec, name)


@contextlib.contextmanager
def optuna_quiet():
    """Optuna's per-trial INFO lines off (our own progress replaces them)."""
    before = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(before)


def open_study(cfg: Mapping, backend: _Backend, worker_index: int = 0):
    """Create or load the config's study in a storage, with a worker's sampler."""
    name = study_name(cfg)
    with optuna_quiet():
        study = optuna.create_study(
            study_name=name,
            storage=backend.storage,
            sampler=make_sampler(cfg, worker_index),
            direction=cfg["sensitivity"]["direction"],
            load_if_exists=True,
        )
    recorded = study.user_attrs.get("bbstudy_study_slice")
    current = study_slice(cfg)
    if recorded is None:
        study.set_user_attr("bbstudy_study_slice", current)
        study.set_user_attr(
            "bbstudy_objective",
            "spectral radius of the reduced map's symbolic Jacobian at its fixed point (paper eqs. 13-14, MODEL.md 5)",
        )
    elif recorded != current:
        raise RuntimeError(f"study {name} in {backend.spec} was created for another config slice")
    return study
