"""Subprocesses under a hang guard that tells a hang from a slow run.

A run is stopped when it has made no progress for :data:`IDLE_LIMIT` seconds: nothing
written to its standard output or error, and no file created, grown or touched under the
folders it is told to watch (a Snakemake run's ``results/`` and ``.snakemake/``, where
its jobs write their logs and progress lines). A run that is slow because the machine is
loaded keeps writing and is never stopped; the failure message says which run hung, for
how long, what was watched, and the last lines it wrote.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

#: [s] the longest a healthy run here stays silent: a numba compile of every kernel or
#: the symbolic generation on a loaded machine (about a minute each on 2 free cores),
#: with a wide margin; a test that legitimately waits longer watches its files too
IDLE_LIMIT = 300.0
POLL = 1.0  # [s] how often the watched folders are looked at


class Hang(AssertionError):
    """A run made no progress for the idle limit and was stopped."""


def tree_signature(paths: Iterable[os.PathLike | str]) -> tuple[int, int, int]:
    """(files, total bytes, newest mtime [ns]) over every file under ``paths``: it changes
    whenever a file is created, removed, grown or touched there."""
    count = size = newest = 0
    for top in map(Path, paths):
        if top.is_file():
            stats = [top.stat()]
        elif top.is_dir():
            stats = []
            for root, _dirs, files in os.walk(top):
                for name in files:
                    try:
                        stats.append(Path(root, name).stat())
                    except FileNotFoundError:  # removed while walking: a change the next look sees
                        continue
        else:
            continue
        for s in stats:
            count, size, newest = count + 1, size + s.st_size, max(newest, s.st_mtime_ns)
    return count, size, newest


class _Watch:
    """Reads a process's pipes (if any) and waits for its end, stopping it as hung when
    neither its output nor ``watch`` has changed for ``idle`` seconds."""

    def __init__(self, proc: subprocess.Popen, what: str, watch: Sequence, idle: float, input: bytes | None = None):
        self.proc, self.what, self.watch, self.idle = proc, what, list(watch), idle
        self.chunks: dict[str, list[bytes]] = {"stdout": [], "stderr": []}
        self.last = time.monotonic()
        self.threads = [
            threading.Thread(target=self._read, args=(name, stream), daemon=True)
            for name, stream in (("stdout", proc.stdout), ("stderr", proc.stderr))
            if stream is not None
        ]
        if proc.stdin is not None:
            self.threads.append(threading.Thread(target=self._write, args=(input or b"",), daemon=True))
        for t in self.threads:
            t.start()

    def _read(self, name: str, stream) -> None:
        # through the stream, not its file descriptor: a caller may have read a line
        # already, and what the stream buffered with it is read first
        text = isinstance(stream, io.TextIOBase)
        while chunk := (stream.readline() if text else stream.read1(65536)):
            self.chunks[name].append(chunk.encode() if text else chunk)
            self.last = time.monotonic()

    def _write(self, data: bytes) -> None:
        try:
            self.proc.stdin.write(data)
            self.proc.stdin.close()
        except BrokenPipeError:  # the process ended without reading it all
            pass

    def output(self, name: str) -> bytes:
        return b"".join(self.chunks[name])

    def wait(self, until: Callable[[], bool] | None = None) -> int | None:
        """The exit code; or ``None`` as soon as ``until()`` holds while it still runs
        (looked at every 20 ms, so that a short moment is not missed)."""
        seen, looked = tree_signature(self.watch), time.monotonic()
        while self.proc.poll() is None:
            if until is not None and until():
                return None
            if time.monotonic() - looked >= POLL:
                signature, looked = tree_signature(self.watch), time.monotonic()
                if signature != seen:
                    seen, self.last = signature, looked
                if looked - self.last >= self.idle:
                    self.stop()
                    raise Hang(self.message())
            time.sleep(0.02 if until is not None else 0.1)
        self._close()
        return self.proc.returncode

    def _close(self, timeout: float | None = None) -> None:
        for t in self.threads:
            t.join(timeout)
        for stream in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()

    def stop(self) -> None:
        with contextlib.suppress(ProcessLookupError):  # its whole group when it has its own (Snakemake's jobs)
            if os.getpgid(self.proc.pid) == self.proc.pid:
                os.killpg(self.proc.pid, signal.SIGKILL)
            else:
                self.proc.kill()
        self.proc.wait()
        self._close(timeout=10)

    def message(self) -> str:
        watched = f" and no file changed under {', '.join(map(str, self.watch))}" if self.watch else ""
        tail = (self.output("stdout") + self.output("stderr")).decode(errors="replace")[-3000:]
        return (
            f"{self.what} hung: no output{watched} for {self.idle:.0f} s, so it was stopped "
            f"(a slow run keeps writing; this one did not). Its last output:\n{tail}"
        )


def _text(data: bytes, text: bool):
    return data.decode(errors="replace").replace("\r\n", "\n") if text else data


def run(
    args: Sequence,
    *,
    watch: Sequence = (),
    idle: float = IDLE_LIMIT,
    input: str | bytes | None = None,
    capture_output: bool = False,
    text: bool = False,
    check: bool = False,
    **popen,
) -> subprocess.CompletedProcess:
    """:func:`subprocess.run` under the hang guard (no wall-clock timeout): stopped, with
    :class:`Hang`, when neither its output nor a file under ``watch`` changed for ``idle`` s."""
    pipe = subprocess.PIPE
    # always read what it prints (its output is the progress watched); what the caller
    # did not ask for is passed on afterwards, for pytest to show on a failure
    asked = {k: capture_output or popen.get(k) is pipe for k in ("stdout", "stderr")}
    streams = {k: popen.pop(k, pipe) for k in ("stdout", "stderr")}
    if isinstance(input, str):
        input = input.encode()
    proc = subprocess.Popen(args, stdin=pipe if input is not None else None, start_new_session=True, **streams, **popen)
    watcher = _Watch(proc, " ".join(map(str, args))[:200], watch, idle, input)
    code = watcher.wait()
    got = {k: _text(watcher.output(k), text) for k in streams}
    for k, sink in (("stdout", sys.stdout), ("stderr", sys.stderr)):
        if streams[k] is pipe and not asked[k] and watcher.chunks[k]:
            sink.write(watcher.output(k).decode(errors="replace"))
    out, err = (got[k] if asked[k] else None for k in ("stdout", "stderr"))
    if check and code != 0:
        raise subprocess.CalledProcessError(code, args, out, err)
    return subprocess.CompletedProcess(args, code, out, err)


def communicate(
    *procs: subprocess.Popen, watch: Sequence = (), idle: float = IDLE_LIMIT, text: bool = True
) -> list[tuple[str | bytes, str | bytes]]:
    """``proc.communicate()`` of each process under the hang guard, their pipes read side
    by side (so that none stalls on a full pipe while another is waited for)."""
    watchers = [_Watch(proc, " ".join(map(str, proc.args))[:200], watch, idle) for proc in procs]
    for watcher in watchers:
        watcher.wait()
    return [(_text(w.output("stdout"), text), _text(w.output("stderr"), text)) for w in watchers]


def wait(proc: subprocess.Popen, *, watch: Sequence, idle: float = IDLE_LIMIT, what: str | None = None) -> int:
    """``proc.wait()`` for a process whose output goes to files under ``watch``."""
    code = _Watch(proc, what or " ".join(map(str, proc.args))[:200], watch, idle).wait()
    assert code is not None
    return code


def wait_until(
    ready: Callable[[], bool], proc: subprocess.Popen, *, watch: Sequence, what: str, idle: float = IDLE_LIMIT
) -> None:
    """Wait, while ``proc`` runs and makes progress, until ``ready()``; fails if ``proc``
    ends first, and stops it as hung if it stops making progress."""
    if _Watch(proc, what, watch, idle).wait(until=ready) is not None and not ready():
        raise AssertionError(f"{what}: the run ended (exit {proc.returncode}) before it happened")


def wait_for(ready: Callable[[], bool], *, watch: Sequence, what: str, idle: float = IDLE_LIMIT) -> None:
    """Poll ``ready()`` while the files under ``watch`` keep changing; fail when they
    have not changed for ``idle`` s and ``ready()`` still does not hold."""
    seen, last = tree_signature(watch), time.monotonic()
    while not ready():
        signature = tree_signature(watch)
        if signature != seen:
            seen, last = signature, time.monotonic()
        if time.monotonic() - last >= idle:
            raise Hang(f"{what}: nothing changed under {', '.join(map(str, watch))} for {idle:.0f} s")
        time.sleep(min(POLL, 0.1))


def watched_folders(workdir: os.PathLike | str) -> list[Path]:
    """Where a Snakemake run in ``workdir`` shows progress: its jobs' outputs and logs
    (``results/``) and Snakemake's own records (``.snakemake/``)."""
    return [Path(workdir) / "results", Path(workdir) / ".snakemake"]
