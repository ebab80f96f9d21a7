"""The numba warm-up of the jobs that run the compiled kernels
(bbstudy.stages.compiled.warm_up_numba): two jobs starting together warm up one after the
other, the second waiting on the lock in the numba cache folder until the first is done
(then it loads what the first compiled). Two processes with a fake warm-up that records
what it saw: the first holds the lock until the test lets it go, and the second is seen
blocked on that lock (``/proc/locks``, Linux) before it does. Without the lock the second
enters while the first is still inside, and the test fails.

The DAG's side (one job of the smoke run compiled, every other loaded; deleting the cache
reruns nothing): tests/workflow/test_workflow.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard

ROOT = Path(__file__).resolve().parents[2]

#: a job's warm-up with a fake compile: ``argv[1]`` the folder it records in, ``argv[2]``
#: its name. It writes what the folder held as it entered (``<name>.in``), the first
#: waits there for the file ``gate``, and each marks its end (``<name>.out``).
JOB = """
import json, sys, time
from pathlib import Path
from bbstudy.stages.compiled import warm_up_numba

folder, name = Path(sys.argv[1]), sys.argv[2]

def fake_warm_up():
    (folder / f"{name}.in").write_text(json.dumps(sorted(p.name for p in folder.iterdir())))
    while name == "first" and not (folder / "gate").exists():
        time.sleep(0.01)
    (folder / f"{name}.out").touch()
    return {"loaded": name != "first", "seconds": 0.0}

print(json.dumps(warm_up_numba(fake_warm_up)))
"""


def blocked_on_flock(pid: int, path: Path) -> bool:
    """Whether process ``pid`` waits for a flock on ``path`` (a ``->`` line of /proc/locks:
    ``1: -> FLOCK  ADVISORY  WRITE <pid> <major>:<minor>:<inode> 0 EOF``)."""
    if not path.exists():
        return False
    inode = path.stat().st_ino
    for line in Path("/proc/locks").read_text().splitlines():
        fields = line.split()
        if "->" in fields and "FLOCK" in fields:
            at = fields.index("FLOCK")
            if int(fields[at + 3]) == pid and int(fields[at + 4].rsplit(":", 1)[1]) == inode:
                return True
    return False


def start_job(tmp_path: Path, script: str, *args) -> subprocess.Popen:
    """``script`` with ``args`` in a fresh interpreter, numba's cache in ``tmp_path/cache``,
    its output in ``tmp_path/<args[1]>.json`` and ``.err`` (files: the hang guard reads a
    pipe once, and each process is watched twice)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("BBSTUDY_CACHE_DIR", None)
    name = args[1]
    with (tmp_path / f"{name}.json").open("w") as out, (tmp_path / f"{name}.err").open("w") as err:
        return subprocess.Popen(
            [sys.executable, "-c", script, *map(str, args)], env=env, stdout=out, stderr=err, start_new_session=True
        )


@pytest.mark.skipif(not Path("/proc/locks").exists(), reason="reads /proc/locks (Linux)")
def test_a_second_job_waits_for_the_first_ones_warm_up(tmp_path):
    cache, seen = tmp_path / "cache", tmp_path / "seen"
    seen.mkdir()
    first = start_job(tmp_path, JOB, seen, "first")
    second = None
    try:
        watched.wait_until((seen / "first.in").exists, first, watch=[seen], what="the first warm-up to start")
        second = start_job(tmp_path, JOB, seen, "second")
        lock = next(iter(cache.rglob(".warmup.lock")))  # in numba's cache folder, wherever it puts it
        blocked = []

        def waits_or_entered() -> bool:
            blocked.append(blocked_on_flock(second.pid, lock))
            return blocked[-1] or (seen / "second.in").exists()

        watched.wait_until(waits_or_entered, second, watch=[seen], what="the second warm-up to wait or start")
        (seen / "gate").touch()
        for proc in (first, second):
            watched.wait(proc, watch=[seen, tmp_path / "first.err", tmp_path / "second.err"])
    finally:
        (seen / "gate").touch()
        for proc in (first, second):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    for name, proc in (("first", first), ("second", second)):
        assert proc.returncode == 0, (tmp_path / f"{name}.err").read_text()
    # the second was waiting on the lock, and started its warm-up once the first had ended
    assert blocked[-1], "the second warm-up did not wait for the lock"
    assert "first.out" in json.loads((seen / "second.in").read_text())
    infos = [json.loads((tmp_path / f"{name}.json").read_text()) for name in ("first", "second")]
    assert [info["lock"] for info in infos] == [str(lock)] * 2
    assert [info["loaded"] for info in infos] == [False, True]  # what the fake warm-ups returned


#: a job's warm-up of one kernel group (``argv[3]``), the first holding it until ``gate``
GROUP_JOB = """
import json, sys, time
from pathlib import Path
from bbstudy.stages.compiled import warm_up_numba

folder, name, group = Path(sys.argv[1]), sys.argv[2], sys.argv[3]

def fake_warm_up(groups):
    (folder / f"{name}.in").write_text(json.dumps(sorted(p.name for p in folder.iterdir())))
    while name == "first" and not (folder / "gate").exists():
        time.sleep(0.01)
    (folder / f"{name}.out").touch()
    return {"loaded": False, "seconds": 0.0, "groups_seen": list(groups)}

print(json.dumps(warm_up_numba(fake_warm_up, groups=[group])))
"""


@pytest.mark.skipif(not Path("/proc/locks").exists(), reason="reads /proc/locks (Linux)")
@pytest.mark.parametrize(("second_group", "waits"), [("exact", False), ("map", True)])
def test_jobs_of_different_kernel_groups_warm_up_side_by_side(tmp_path, second_group, waits):
    """A job warming up the map's kernels does not hold up one that needs the exact
    engine's (each group has its own lock); one that needs the map's too waits."""
    cache, seen = tmp_path / "cache", tmp_path / "seen"
    seen.mkdir()
    first = start_job(tmp_path, GROUP_JOB, seen, "first", "map")
    second = None
    try:
        watched.wait_until((seen / "first.in").exists, first, watch=[seen], what="the first warm-up to start")
        second = start_job(tmp_path, GROUP_JOB, seen, "second", second_group)
        lock = next(iter(cache.rglob(".warmup-map.lock")))

        def waits_or_entered() -> bool:
            return blocked_on_flock(second.pid, lock) or (seen / "second.in").exists()

        watched.wait_until(waits_or_entered, second, watch=[seen], what="the second warm-up to wait or start")
        entered_before_gate = (seen / "second.in").exists()
        (seen / "gate").touch()
        for proc in (first, second):
            watched.wait(proc, watch=[seen, tmp_path / "first.err", tmp_path / "second.err"])
    finally:
        (seen / "gate").touch()
        for proc in (first, second):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    for name, proc in (("first", first), ("second", second)):
        assert proc.returncode == 0, (tmp_path / f"{name}.err").read_text()
    assert entered_before_gate != waits
    info = json.loads((tmp_path / "second.json").read_text())
    assert info["groups"][second_group]["groups_seen"] == [second_group]
    assert info["groups"][second_group]["lock"].endswith(f".warmup-{second_group}.lock")


@pytest.mark.parametrize(("engine", "loop"), [("exact", "exact"), ("fast", "dop853")])
def test_a_stage_warms_up_the_kernels_it_runs(engine, loop):
    from bbstudy.engines.fast.warmup import KERNEL_GROUPS
    from bbstudy.stages import COMPILED, kernel_groups

    config = {"matsuoka": {"engine": engine}}
    assert kernel_groups("stability_region_shard", config) == ("map",)
    assert kernel_groups("matsuoka_stability_shard", config) == (loop,)
    assert kernel_groups("reading_tables", config) == ("map", loop)
    assert all(set(kernel_groups(stage, config)) <= set(KERNEL_GROUPS) for stage in COMPILED)


def test_an_unknown_kernel_group_is_refused():
    from bbstudy.engines.fast.warmup import warm_up

    with pytest.raises(ValueError, match=r"kernel groups \['scipy'\] are not among"):
        warm_up(("scipy",))
