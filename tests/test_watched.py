"""The tests' hang guard (tests/watched.py): it stops a run that makes no progress and
lets a slow one finish, whether its progress is output or files."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import watched

PY = sys.executable
# prints a line every 0.2 s for 2 s: slow, never idle for long
TICKING = "import time\nfor i in range(10):\n    print(i, flush=True); time.sleep(0.2)\n"


def test_a_silent_run_is_stopped_as_hung_and_the_message_says_so(tmp_path):
    marker = tmp_path / "finished"
    code = f"import time, pathlib\nprint('started', flush=True)\ntime.sleep(60)\npathlib.Path({str(marker)!r}).touch()"
    start = time.monotonic()
    with pytest.raises(watched.Hang) as hung:
        watched.run([PY, "-c", code], watch=[tmp_path], idle=1.5, capture_output=True, text=True)
    assert time.monotonic() - start < 30  # stopped, not waited out
    message = str(hung.value)
    assert message.startswith(f"{PY} -c ") and " hung: no output and no file changed under " in message
    assert "for 2 s" in message and message.rstrip().endswith("started")
    time.sleep(0.5)
    assert not marker.exists()  # killed, not left running


def test_a_slow_run_that_keeps_printing_finishes():
    done = watched.run([PY, "-c", TICKING], idle=1.0, capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.split() == [str(i) for i in range(10)]


def test_a_silent_run_that_keeps_writing_files_finishes(tmp_path):
    touch = f"pathlib.Path({str(tmp_path)!r}, str(i)).touch()"
    code = f"import time, pathlib\nfor i in range(10):\n    {touch}; time.sleep(0.2)"
    done = watched.run([PY, "-c", code], watch=[tmp_path], idle=1.0)
    assert done.returncode == 0 and len(list(tmp_path.iterdir())) == 10


def test_it_behaves_as_subprocess_run(tmp_path):
    code = "import sys\nprint(sys.stdin.read().upper())\nprint('err', file=sys.stderr)\nsys.exit(3)"
    done = watched.run([PY, "-c", code], input="abc", capture_output=True, text=True, cwd=tmp_path)
    assert (done.returncode, done.stdout, done.stderr) == (3, "ABC\n", "err\n")
    with pytest.raises(subprocess.CalledProcessError) as failed:
        watched.run([PY, "-c", code], input=b"x", capture_output=True, check=True)
    assert failed.value.stdout == b"X\n"
    assert watched.run([PY, "-c", "print(1)"]).stdout is None  # not asked for, as subprocess.run


def test_communicate_reads_several_processes_side_by_side():
    big = "import sys\nsys.stdout.write('x' * 1_000_000)"  # more than a pipe holds: would stall unread
    procs = [subprocess.Popen([PY, "-c", big], stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]
    outputs = watched.communicate(*procs, idle=30)
    assert [len(out) for out, _ in outputs] == [1_000_000, 1_000_000]


def test_wait_until_returns_on_the_moment_and_fails_when_the_run_ends_first(tmp_path):
    flag = tmp_path / "flag"
    code = f"import time, pathlib\ntime.sleep(0.5)\npathlib.Path({str(flag)!r}).touch()\ntime.sleep(30)"
    proc = subprocess.Popen([PY, "-c", code], start_new_session=True)
    try:
        watched.wait_until(flag.exists, proc, watch=[tmp_path], what="the flag", idle=20)
        assert proc.poll() is None
    finally:
        proc.kill()
        proc.wait()
    quick = subprocess.Popen([PY, "-c", "pass"])
    with pytest.raises(AssertionError, match=r"nothing: the run ended \(exit 0\) before it happened"):
        watched.wait_until((tmp_path / "never").exists, quick, watch=[tmp_path], what="nothing", idle=20)


def test_wait_for_fails_when_nothing_changes(tmp_path):
    with pytest.raises(watched.Hang, match=r"^the impossible: nothing changed under .* for 1 s$"):
        watched.wait_for(lambda: False, watch=[tmp_path], what="the impossible", idle=1.0)
