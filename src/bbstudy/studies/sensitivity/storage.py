"""Where a sensitivity study lives: Optuna's journal file or an RDB (PostgreSQL) with
heartbeats, and the study itself (readable name, metric name, attributes).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path

import optuna
from optuna.exceptions import ExperimentalWarning, UpdateFinishedTrialError
from optuna.trial import TrialState

from bbstudy.io.paths import OUTPUTS
from bbstudy.io.provenance import mask_url_password, register_secret, register_url_secrets
from bbstudy.studies.sensitivity.journal import GuardedJournalBackend, check_journal
from bbstudy.studies.sensitivity.space import make_sampler, study_name, study_slice

# sqlalchemy is imported only where an RDB storage needs it (about 0.2 s; the journal
# file storage never does).

#: the journal file's name in the output directory
JOURNAL_FILE = Path(OUTPUTS["sensitivity_journal"]).name
#: the study's one objective, as Optuna (and optuna-dashboard) names it
METRIC_NAME = "spectral_radius"
#: RDB storages: seconds between two heartbeats of a running trial
HEARTBEAT_INTERVAL = 60
#: RDB storages: a running trial without a heartbeat for this long is failed (and retried)
GRACE_PERIOD = 120
#: how often a trial whose worker was lost is retried with the same parameters
MAX_RETRY = 3

_RDB_SCHEMES = ("postgresql", "postgresql+psycopg2")
#: attempts at opening an RDB storage while another worker creates Optuna's tables
_OPEN_ATTEMPTS = 5


class StorageError(ValueError):
    """A storage URL that cannot be used; the message never holds the password."""


@dataclasses.dataclass(frozen=True)
class StorageSpec:
    """Where a study lives: ``kind`` ``journal`` (a file path) or ``rdb`` (a URL).

    ``heartbeat_interval`` and ``grace_period`` (seconds) apply to an RDB: every running
    trial records a heartbeat, and one without a heartbeat for ``grace_period`` (its
    worker was killed) is failed by the next worker and retried with the same parameters,
    up to ``max_retry`` times (Optuna's ``RetryHeartbeatStaleTrialCallback``).
    ``str()`` and ``repr()`` mask the URL's password.
    """

    kind: str
    location: str
    heartbeat_interval: int = HEARTBEAT_INTERVAL
    grace_period: int = GRACE_PERIOD
    max_retry: int = MAX_RETRY

    def describe(self) -> str:
        """The location with any URL password masked."""
        return mask_url_password(self.location)

    def __str__(self) -> str:
        return self.describe()

    def __repr__(self) -> str:
        return f"StorageSpec(kind={self.kind!r}, location={self.describe()!r})"


def parse_storage(url: str | None, out_dir) -> StorageSpec:
    """The storage of a run: the journal file in ``out_dir`` or the RDB at ``url``.

    The URL's password (also one in its query, ``?password=``) is registered as a secret
    first (:func:`bbstudy.io.provenance.register_secret`), so that no text this process
    prints or writes holds it, whatever a library echoes.

    Raises
    ------
    StorageError
        A URL that is not ``postgresql://[user[:password]@]host[:port]/database``, or
        whose password holds an unescaped ``@`` (the message never contains the password).
    """
    if url is None:
        return StorageSpec("journal", str(Path(out_dir) / JOURNAL_FILE))
    register_url_secrets(url)  # the password as the URL spells it, and its pieces
    # sqlalchemy (here and below) only on the PostgreSQL path: optional for journal users, ~0.2 s to import
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except Exception:  # noqa: BLE001 - any parse failure is the same bad input
        raise StorageError("is not a database URL; expected postgresql://user:password@host[:port]/database") from None
    register_secret(parsed.password)
    for key, value in parsed.query.items():
        if key.lower() in ("password", "sslpassword"):
            for one in (value,) if isinstance(value, str) else value:
                register_secret(one)
    if parsed.drivername not in _RDB_SCHEMES:
        raise StorageError(
            f"unsupported scheme {parsed.drivername!r}; expected postgresql://user:password@host[:port]/"
            "database (without --storage, the journal file in --out-dir)"
        )
    if "@" in (parsed.host or ""):  # user:p@ss@host: the URL parser takes "ss@host" for the host
        raise StorageError("the password holds an unescaped '@'; write it as %40 (percent-escaped)")
    if not parsed.database:
        raise StorageError("names no database; expected postgresql://user:password@host[:port]/database")
    return StorageSpec("rdb", url)


def one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return mask_url_password(f"{type(exc).__name__}: {text[0] if text else ''}".strip())


@contextlib.contextmanager
def _experimental_ok(*names: str) -> Iterator[None]:
    """Optuna's ExperimentalWarning off for the named features only.

    The heartbeat (``heartbeat_interval``), the stale-trial retry
    (``RetryHeartbeatStaleTrialCallback``, ``retry_history``) and ``set_metric_names``
    are Optuna's documented way to do what they do, marked experimental in Optuna 5.1;
    pytest makes every warning an error, so each use names what it accepts.
    """
    with warnings.catch_warnings():
        for name in names:
            warnings.filterwarnings("ignore", message=rf".*\b{name}\b.* experimental", category=ExperimentalWarning)
        yield


def retry_callback(max_retry: int = MAX_RETRY):
    """Optuna's ``RetryHeartbeatStaleTrialCallback``: re-queue a lost trial's parameters."""
    with _experimental_ok("RetryHeartbeatStaleTrialCallback"):
        return optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=max_retry)


def retried_numbers(trials) -> set[int]:
    """Numbers of the trials that were failed because their worker was lost and retried
    (each retry's ``RetryHeartbeatStaleTrialCallback.retry_history``)."""
    history = optuna.storages.RetryHeartbeatStaleTrialCallback.retry_history
    with _experimental_ok("retry_history"):
        return {number for t in trials for number in history(t)}


def _open_rdb(spec: StorageSpec):
    """``RDBStorage`` with heartbeats and the retry of lost trials.

    Opening an RDBStorage creates Optuna's tables and version rows when they are
    missing; two workers doing that at once on a fresh database collide (a duplicate
    key), and the one that lost opens it again, tables in place.
    """
    from sqlalchemy.exc import IntegrityError, ProgrammingError

    callback = retry_callback(spec.max_retry)
    for attempt in range(_OPEN_ATTEMPTS):
        try:
            with _experimental_ok("heartbeat_interval"):
                return optuna.storages.RDBStorage(
                    spec.location,
                    heartbeat_interval=int(spec.heartbeat_interval),
                    grace_period=int(spec.grace_period),
                    heartbeat_stale_trial_callback=callback,
                )
        except (IntegrityError, ProgrammingError):
            if attempt == _OPEN_ATTEMPTS - 1:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def _close(storage) -> None:
    if isinstance(storage, optuna.storages.RDBStorage):
        with contextlib.suppress(Exception):
            storage.remove_session()
        with contextlib.suppress(Exception):
            storage.engine.dispose()


@contextlib.contextmanager
def open_storage(spec: StorageSpec) -> Iterator[optuna.storages.BaseStorage]:
    """The Optuna storage of ``spec``, closed after the block (an RDB: connected, set up,
    heartbeats on); :class:`StorageError` if it cannot be opened.

    A journal file is checked before Optuna reads it
    (:func:`~bbstudy.studies.sensitivity.journal.check_journal`: a damaged one raises
    :class:`~bbstudy.studies.sensitivity.journal.JournalDamaged`, the file untouched)
    and is never appended to after a broken last line
    (:class:`~bbstudy.studies.sensitivity.journal.GuardedJournalBackend`).
    """
    if spec.kind == "journal":
        path = Path(spec.location)
        damage = check_journal(path)
        if damage is not None:
            raise damage
        path.parent.mkdir(parents=True, exist_ok=True)
        storage = optuna.storages.JournalStorage(GuardedJournalBackend(str(path)))
    elif spec.kind == "rdb":
        try:
            storage = _open_rdb(spec)
        except Exception as exc:  # noqa: BLE001 - connection, authentication, permissions
            raise StorageError(f"cannot open the storage ({one_line(exc)})") from None
    else:
        raise ValueError(f"storage kind {spec.kind!r}")
    try:
        yield storage
    finally:
        _close(storage)


@contextlib.contextmanager
def optuna_quiet(level: int = optuna.logging.WARNING) -> Iterator[None]:
    """Optuna's per-trial INFO lines off (our own progress replaces them); ``level``
    ``optuna.logging.ERROR`` also drops its two warnings per failed trial."""
    before = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(level)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(before)


def open_study(cfg: Mapping, storage, worker_index: int = 0, study: int = 0):
    """Create or load the config's study number ``study`` in a storage, with a worker's
    sampler (every study of a config lives in the same storage, under its own name:
    :func:`~bbstudy.studies.sensitivity.space.study_name`).

    A new study gets its metric name (:data:`METRIC_NAME`, which optuna-dashboard and
    ``trials_dataframe`` show instead of "Objective 0") and user attributes saying what
    it computes; a study of the same name created for another config slice is refused.
    """
    index = int(study)
    name = study_name(cfg, index)
    with optuna_quiet():
        opened = optuna.create_study(
            study_name=name,
            storage=storage,
            sampler=make_sampler(cfg, worker_index, index),
            direction=cfg["sensitivity"]["direction"],
            load_if_exists=True,
        )
    recorded = opened.user_attrs.get("bbstudy_study_slice")
    current = study_slice(cfg)
    if recorded is None:
        opened.set_user_attr("bbstudy_study_slice", current)
        opened.set_user_attr(
            "bbstudy_objective",
            "spectral radius of the reduced map's symbolic Jacobian at its fixed point (paper eqs. 13-14, MODEL.md 5)",
        )
        opened.set_user_attr(
            "bbstudy_metric",
            f"{METRIC_NAME}: largest eigenvalue modulus [-], {cfg['sensitivity']['direction']}d; "
            "below 1 the bouncing is stable",
        )
        opened.set_user_attr("bbstudy_run", str(cfg["run"]))
        opened.set_user_attr("bbstudy_study_index", index)
    elif recorded != current:
        raise RuntimeError(f"study {name} was created for another config slice")
    with _experimental_ok("metric_names", "set_metric_names"):
        if opened.metric_names is None:
            opened.set_metric_names([METRIC_NAME])
    return opened


def fail_running(study, max_retry: int = MAX_RETRY) -> list[int]:
    """Tell ``FAIL`` every trial the study holds as ``RUNNING`` and queue its retry.

    For a storage without heartbeats (the journal file) whose workers are all gone: a
    trial whose worker was killed stays ``RUNNING`` forever. Each is failed
    (``study.tell(number, state=FAIL)``) and handed to Optuna's
    ``RetryHeartbeatStaleTrialCallback``, as an RDB's heartbeat would, so its parameters
    run again and the study still reaches its budget. Only when no other worker can be
    running on the storage: on the journal, while this process holds it alone
    (:meth:`~bbstudy.studies.sensitivity.journal.JournalUse.when_alone`). A trial that
    another process finished meanwhile is left as it is.

    Returns the numbers of the trials failed.
    """
    callback = retry_callback(max_retry)
    failed = []
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        try:
            frozen = study.tell(trial.number, state=TrialState.FAIL)
        except (UpdateFinishedTrialError, ValueError):  # finished by its worker or failed by another process
            continue
        callback(study, frozen)
        failed.append(trial.number)
    return failed


def fail_stale(study) -> None:
    """An RDB's stale trials (no heartbeat for the grace period) failed and retried now
    (``optuna.storages.fail_stale_trials``; every trial a worker starts does it too)."""
    with _experimental_ok("fail_stale_trials"):
        optuna.storages.fail_stale_trials(study)
