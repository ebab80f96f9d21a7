"""A damaged entry of numba's cache is removed before numba reads it, so its kernel
compiles again: numba itself fails every process that loads a garbage index or a cut
kernel file with an ``UnpicklingError`` (shown here first, on a kernel of a scratch
module), and the warm-up of every job that runs the compiled kernels checks its folder."""

from __future__ import annotations

import os
import pickle
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard

from bbstudy.io.numba_cache import discard_damaged_entries

KERNEL = """
import numba
@numba.njit(cache=True)
def twice(x):
    return 2 * x
"""
RUN = "import sys; sys.path.insert(0, sys.argv[1]); import scratch; print(scratch.twice(21))"


def _run(folder: Path, cache: Path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return watched.run([sys.executable, "-c", RUN, str(folder)], env=env, capture_output=True, text=True, check=False)


@pytest.mark.numba
@pytest.mark.parametrize("damage", ["garbage index", "cut kernel"])
def test_numba_fails_on_a_damaged_entry_and_the_check_lets_it_compile_again(tmp_path, damage):
    (tmp_path / "scratch.py").write_text(KERNEL)
    cache = tmp_path / "cache"
    assert _run(tmp_path, cache).stdout.strip() == "42"
    (index,) = cache.rglob("*.nbi")
    (kernel,) = cache.rglob("*.nbc")
    if damage == "garbage index":
        index.write_bytes(b"{not a pickle")
    else:
        kernel.write_bytes(kernel.read_bytes()[: kernel.stat().st_size // 2])
    failed = _run(tmp_path, cache)
    assert failed.returncode != 0 and "Error" in failed.stderr  # numba's own failure, every time
    removed = discard_damaged_entries(cache, say=False)
    assert removed == sorted([index, kernel]) if damage == "garbage index" else removed == [kernel]
    again = _run(tmp_path, cache)
    assert again.returncode == 0 and again.stdout.strip() == "42", again.stderr
    assert discard_damaged_entries(cache, say=False) == []  # what it wrote anew is whole


def test_whole_entries_stay_and_the_one_line_names_the_folder(tmp_path, capsys):
    good = tmp_path / "m" / "f-1.py311.nbi"
    good.parent.mkdir()
    good.write_bytes(pickle.dumps("0.68") + pickle.dumps((1.0, {"sig": "f-1.py311.1.nbc"})))
    (tmp_path / "m" / "f-1.py311.1.nbc").write_bytes(pickle.dumps(("code", b"\0" * 100)))
    cut = tmp_path / "m" / "g-2.py311.nbi"
    cut.write_bytes(pickle.dumps("0.68"))  # its second pickle missing
    (tmp_path / "m" / "g-2.py311.1.nbc").write_bytes(pickle.dumps("data"))
    removed = discard_damaged_entries(tmp_path)
    assert [p.name for p in removed] == ["g-2.py311.1.nbc", "g-2.py311.nbi"]
    assert good.exists() and (tmp_path / "m" / "f-1.py311.1.nbc").exists()
    err = capsys.readouterr().err
    assert err == f"bbstudy: numba's cache {tmp_path} held 2 damaged file(s); removed, their kernels compile again\n"
    assert discard_damaged_entries(tmp_path) == [] and capsys.readouterr().err == ""


def test_the_warm_up_of_a_job_checks_its_folder(tmp_path, monkeypatch):
    from bbstudy.io.paths import numba_cache_dir
    from bbstudy.stages.compiled import warm_up_numba

    monkeypatch.setenv("BBSTUDY_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    folder = numba_cache_dir()
    damaged = folder / "bbstudy" / "k-1.py311.nbi"
    damaged.parent.mkdir(parents=True)
    damaged.write_bytes(b"\x80\x05garbage")
    info = warm_up_numba(warm_up=lambda: {"loaded": True})
    assert info["loaded"] and not damaged.exists()


@pytest.mark.numba
def test_the_fast_engine_checks_its_folder_on_import(tmp_path):
    """The CLI's path (no job's warm-up): the engine's import removes the damage first."""
    code = (
        "from bbstudy.io.paths import numba_cache_dir; d = numba_cache_dir() / 'bbstudy'; d.mkdir(parents=True); "
        "(d / 'k-1.py311.nbi').write_bytes(b'garbage'); import bbstudy.engines.fast as f; "
        "print((f.CACHE_DIR / 'bbstudy' / 'k-1.py311.nbi').exists())"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | {"BBSTUDY_CACHE_DIR": str(tmp_path)}
    done = watched.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False" and "held 1 damaged file(s); removed" in done.stderr
