"""``pip install .`` gives a command that computes anywhere: a real (non-editable) install
of the package into a fresh virtual environment, then ``bbstudy fixed-point --json`` in an
empty folder. The default config and the schema come from the package, every cache goes
to the user's cache folder (here a temporary ``XDG_CACHE_HOME``), and neither the empty
folder nor the repository's source tree gets a file.

The new environment reuses this one's dependencies (a ``.pth`` file naming a folder of
links to this environment's site-packages, without bbstudy itself, so pip neither sees
nor touches the editable install); the package is built as a wheel from a copy of the
repository's files (building in the checkout would write ``build/`` and egg-info there).
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard
from checkout import copy_repo  # tests/checkout.py, beside postgres.py

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


def can_build_without_isolation() -> bool:
    """This environment has the build backend's requirements (setuptools with a wheel
    builder: setuptools >= 70.1, or the ``wheel`` package)."""
    try:
        import setuptools
    except ImportError:
        return False
    major, minor = (int(x) for x in setuptools.__version__.split(".")[:2])
    return major >= 68 and ((major, minor) >= (70, 1) or importlib.util.find_spec("wheel") is not None)


def clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("BBSTUDY_", "NUMBA_", "PYTHON", "VIRTUAL_ENV"))}
    return {**env, **extra}


def run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    done = watched.run(cmd, capture_output=True, text=True, check=False, **kwargs)
    assert done.returncode == 0, f"{' '.join(map(str, cmd))} exited {done.returncode}\n{done.stdout}\n{done.stderr}"
    return done


def numba_files(folder: Path) -> set[Path]:
    return {p for pattern in ("*.nbi", "*.nbc") for p in folder.rglob(pattern)}


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A virtual environment with bbstudy installed from a wheel; its bin folder."""
    base = tmp_path_factory.mktemp("install")
    source = copy_repo(base / "source")
    assert (source / "config.yaml").is_symlink()  # copied as the link it is

    # without isolation when this environment can build (else pip fetches the backend)
    build = ["--no-build-isolation"] if can_build_without_isolation() else []
    run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", *build, "-w", str(base / "dist"), str(source)],
        env=clean_env(),
    )
    (wheel,) = (base / "dist").glob("bbstudy-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        # the real content, not a link: the packaged default config is the repository's config.yaml
        assert zf.read("bbstudy/config/default.yaml") == (ROOT / "config.yaml").read_bytes()
        assert zf.read("bbstudy/config/schema.yaml") == (ROOT / "workflow/schemas/config.schema.yaml").read_bytes()
        assert "bbstudy/report/figures/bbstudy.mplstyle" in zf.namelist()

    venv = base / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    # this environment's dependencies, but not bbstudy (nor the link to the checkout)
    deps = base / "deps"
    deps.mkdir()
    for entry in Path(sysconfig.get_paths()["purelib"]).iterdir():
        if entry.name.startswith(("bbstudy", "__editable__")) or entry.suffix == ".pth":
            continue
        (deps / entry.name).symlink_to(entry)
    site = run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    Path(site, "bbstudy_test_deps.pth").write_text(f"{deps}\n")
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", str(wheel)], env=clean_env())
    where = run([str(python), "-c", "import bbstudy; print(bbstudy.__file__)"], env=clean_env()).stdout.strip()
    assert Path(where).is_relative_to(venv), where  # the installed copy, not the checkout
    return venv / "bin"


@pytest.fixture
def empty(tmp_path):
    """An empty working folder and a user cache folder (XDG_CACHE_HOME) of its own."""
    work, cache = tmp_path / "work", tmp_path / "xdg"
    work.mkdir()
    home = tmp_path / "home"
    home.mkdir()
    return work, cache, clean_env(XDG_CACHE_HOME=str(cache), HOME=str(home))


def test_fixed_point_in_an_empty_folder(installed, empty):
    work, cache, env = empty
    before = numba_files(ROOT / "src")
    done = run([str(installed / "bbstudy"), "fixed-point", "--json"], cwd=work, env=env)
    result = json.loads(done.stdout)
    assert result["found"] is True and result["residual"] < 1e-10
    assert result["stable"] in (True, False) and len(result["eigenvalues"]) == 4
    # the packaged default config: the repository's values
    defaults = yaml.safe_load((ROOT / "config.yaml").read_text())
    assert result["arm_stiffness"] == defaults["arm"]["stiffness"]
    assert result["ball_mass"] == defaults["ball"]["mass"]
    # nothing in the working folder, the symbolic cache in the user's cache folder
    assert list(work.iterdir()) == []
    assert list((cache / "bbstudy" / "symbolic").glob("*/manifest.json"))
    assert numba_files(ROOT / "src") == before


def test_missing_config_is_one_line_and_exit_2(installed, empty):
    work, _, env = empty
    done = watched.run(
        [str(installed / "bbstudy"), "fixed-point", "--config", str(work / "missing.yaml")],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "missing.yaml" in lines[0] and "no such file" in lines[0], done.stderr
    assert list(work.iterdir()) == []


#: compile (or load) one kernel, the smallest (under a second): every kernel caches in
#: the one folder that bbstudy.engines.fast gives numba on import; the DAG's and the
#: module's tests compile them all (the warm-up of their first numba job)
ONE_KERNEL = """
import json
import numpy as np
from bbstudy.engines.fast import CACHE_DIR, dop853, param_record
dop853._cpg_zeta(np.zeros(4), np.zeros(1), param_record(fill=1.0), 1e-11, 1e-12, np.empty(1))
stats = dop853._cpg_zeta.stats
print(json.dumps({"cache_dir": str(CACHE_DIR), "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def test_numba_caches_in_the_user_cache_folder(installed, empty):
    """The compiled kernels go to the user's cache folder: not beside the installed
    package, not into the checkout, not into the working folder."""
    work, cache, env = empty
    before = numba_files(ROOT / "src")
    info = json.loads(run([str(installed / "python"), "-c", ONE_KERNEL], cwd=work, env=env).stdout)
    assert Path(info["cache_dir"]).parent == cache / "bbstudy" / "numba"  # its fingerprint's folder there
    assert (info["hits"], info["misses"]) == (0, 1)  # compiled
    assert numba_files(cache / "bbstudy" / "numba")
    assert not numba_files(installed.parent)  # nothing beside the installed package
    assert numba_files(ROOT / "src") == before
    assert list(work.iterdir()) == []
    # a second process loads the kernel from there instead of compiling it
    again = json.loads(run([str(installed / "python"), "-c", ONE_KERNEL], cwd=work, env=env).stdout)
    assert (again["hits"], again["misses"]) == (1, 0)


def test_a_table_records_its_provenance(installed, empty, tmp_path):
    """Provenance from an installed package (not a git checkout): git commit "none"."""
    work, _, env = empty
    out = tmp_path / "out" / "a.parquet"
    out.parent.mkdir()
    cmd = ["simulate", "--model", "sinus", "--engine", "map", "--bounces", "5", "--out", str(out)]
    run([str(installed / "bbstudy"), *cmd], cwd=work, env=env)
    shown = run([str(installed / "bbstudy"), "inspect", str(out)], cwd=work, env=env).stdout
    assert re.search(r"^git_commit: none$", shown, re.MULTILINE), shown
    assert list(work.iterdir()) == []


def test_the_public_api_in_an_installed_wheel(installed, empty):
    """The README's Python API line, in the installed wheel's environment, from an empty
    folder: a fixed point of the packaged default config."""
    work, _, env = empty
    code = "import bbstudy; r = bbstudy.fixed_point(bbstudy.load_config()); print(r['found'], r['spectral_radius'])"
    done = run([str(installed / "python"), "-c", code], cwd=work, env=env)
    found, rho = done.stdout.split()
    assert found == "True" and 0.0 < float(rho) < 1.0
    assert list(work.iterdir()) == []
