"""A throw-away PostgreSQL server for the tests, from Debian's ``postgresql`` package.

:class:`PostgresServer` installs the package if ``initdb``/``pg_ctl`` are missing
(``apt-get install -y postgresql``, as root; CI runs as root on a fresh machine), runs
``initdb`` into a new temporary directory as a non-root user (PostgreSQL refuses to run
as root: the package's ``postgres`` user through ``runuser``), starts the server on a
free localhost port with its unix socket in that directory, creates a login role with a
random password and a database, and stops the server and removes the directory in
:meth:`stop`. Nothing outside the temporary directory is touched, except the package
installation when it was missing.
"""

from __future__ import annotations

import os
import pwd
import re
import secrets
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import watched  # beside this file: subprocesses under a hang guard

#: [s] pg_ctl's own wait for the server to accept connections (a second or two here;
#: generous for a loaded machine): a failure to start, not a hang guard
START_TIMEOUT = 300


def _version_key(path: Path) -> tuple:
    return tuple(int(x) for x in re.findall(r"\d+", Path(path).parent.name) or [0])


def find_bindir() -> Path | None:
    """The directory of ``initdb`` and ``pg_ctl``: the newest /usr/lib/postgresql/*/bin, else PATH."""
    for bindir in sorted(Path("/usr/lib/postgresql").glob("*/bin"), key=_version_key, reverse=True):
        if all(os.access(bindir / exe, os.X_OK) for exe in ("initdb", "pg_ctl", "postgres")):
            return bindir
    initdb, pg_ctl = shutil.which("initdb"), shutil.which("pg_ctl")
    if initdb and pg_ctl:
        return Path(os.path.realpath(initdb)).parent
    return None


def ensure_installed() -> Path:
    """``find_bindir()``, installing Debian's ``postgresql`` first if needed (root only)."""
    bindir = find_bindir()
    if bindir is not None:
        return bindir
    if os.geteuid() != 0:
        raise RuntimeError("PostgreSQL is not installed and installing it needs root: apt-get install -y postgresql")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", "--no-install-recommends", "postgresql"]):
        done = watched.run(cmd, env=env, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr[-2000:]}")
    bindir = find_bindir()
    if bindir is None:
        raise RuntimeError("apt-get installed postgresql but initdb/pg_ctl are not in /usr/lib/postgresql/*/bin")
    return bindir


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _server_user() -> str | None:
    """The non-root user the server runs as (None: the current, non-root, user)."""
    if os.geteuid() != 0:
        return None
    try:
        pwd.getpwnam("postgres")  # created by the Debian package
        return "postgres"
    except KeyError:
        subprocess.run(
            ["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", "bbstudy-pg"],
            check=True,
            capture_output=True,
        )
        return "bbstudy-pg"


class PostgresServer:
    """A running PostgreSQL server with one database and one password-protected role.

    Attributes
    ----------
    url : str
        ``postgresql://<user>:<password>@127.0.0.1:<port>/<database>``.
    password : str
        The role's password (random, to check that it never lands in an output).
    """

    def __init__(self, user: str = "bbstudy", database: str = "optuna"):
        self.bindir = ensure_installed()
        self.os_user = _server_user()
        self.root = Path(tempfile.mkdtemp(prefix="bbstudy-pg-"))
        self.data = self.root / "data"
        self.logfile = self.root / "server.log"
        if self.os_user is not None:
            info = pwd.getpwnam(self.os_user)
            os.chown(self.root, info.pw_uid, info.pw_gid)
        self.root.chmod(0o700)
        self.user, self.database = user, database
        self.password = "pw" + secrets.token_hex(16)
        self.started = False
        try:
            self._initdb()
            self._start()
            self._create_role_and_database()
        except BaseException:
            self.stop()
            raise
        self.url = f"postgresql://{user}:{self.password}@127.0.0.1:{self.port}/{database}"

    def _run(self, *cmd: str) -> subprocess.CompletedProcess:
        argv = [str(c) for c in cmd]
        if self.os_user is not None:
            argv = ["runuser", "-u", self.os_user, "--", *argv]
        done = watched.run(argv, capture_output=True, text=True, cwd=self.root, check=False)
        if done.returncode != 0:
            log = self.logfile.read_text()[-3000:] if self.logfile.exists() else ""
            raise RuntimeError(
                f"{' '.join(map(str, cmd))} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}\n{log}"
            )
        return done

    def _initdb(self) -> None:
        self._run(
            self.bindir / "initdb",
            "-D",
            self.data,
            "-U",
            "admin",
            "--auth-local=trust",
            "--auth-host=scram-sha-256",
            "-E",
            "UTF8",
            "--no-sync",
        )

    def _start(self) -> None:
        for attempt in range(3):  # the free port may be taken between the check and the start
            self.port = free_port()
            try:
                self._pg_ctl_start()
                return
            except RuntimeError:
                if attempt == 2:
                    raise
                time.sleep(0.5)

    def _pg_ctl_start(self) -> None:
        opts = (
            f"-p {self.port} -k {self.root} -c listen_addresses=127.0.0.1 -c fsync=off "
            "-c synchronous_commit=off -c full_page_writes=off"
        )
        self._run(
            self.bindir / "pg_ctl",
            "-D",
            self.data,
            "-l",
            self.logfile,
            "-o",
            opts,
            "-w",
            "-t",
            str(START_TIMEOUT),
            "start",
        )
        self.started = True

    def halt(self) -> None:
        """Stop the server as an outage does (immediate shutdown: connections cut, no
        checkpoint), keeping its data for :meth:`restart`."""
        self._run(self.bindir / "pg_ctl", "-D", self.data, "-m", "immediate", "-w", "stop")
        self.started = False

    def restart(self) -> None:
        """Start a halted server again, on its port (its URL unchanged)."""
        self._pg_ctl_start()

    def _create_role_and_database(self) -> None:
        import psycopg2
        from psycopg2 import sql

        conn = psycopg2.connect(host=str(self.root), port=self.port, user="admin", dbname="postgres")
        conn.autocommit = True
        try:
            with conn.cursor() as cur:
                cur.execute(
                    sql.SQL("CREATE ROLE {} LOGIN PASSWORD %s").format(sql.Identifier(self.user)), [self.password]
                )
                cur.execute(
                    sql.SQL("CREATE DATABASE {} OWNER {}").format(
                        sql.Identifier(self.database), sql.Identifier(self.user)
                    )
                )
        finally:
            conn.close()

    def stop(self) -> None:
        """Stop the server (fast shutdown) and remove its directory."""
        if self.started:
            try:
                self._run(self.bindir / "pg_ctl", "-D", self.data, "-m", "fast", "-w", "stop")
            finally:
                self.started = False
        shutil.rmtree(self.root, ignore_errors=True)
