"""Shared fixtures: the default config, the symbolic map, one smoke run of a copy of
the repository, the numba kernels compiled once; and the test groups of `make test`'s
two workers (pytest-xdist)."""

import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def default_config():
    with (ROOT / "config.yaml").open() as fh:
        return yaml.safe_load(fh)


@pytest.fixture(scope="session")
def symbolic_map(tmp_path_factory):
    """The generated symbolic map, once per test session (a fresh cache)."""
    from bbstudy.analysis.symbolic import generate

    return generate(tmp_path_factory.mktemp("symbolic-cache"))


@pytest.fixture(scope="session")
def smoke_session(tmp_path_factory):
    """A copy of the repository's files in which the smoke DAG ran to its end, once per
    session (as a user runs it: a clean environment, its own numba cache, the local
    profile), with Snakemake's output and the DAG's wall time [s]: the run the tests that
    only read or plan share, and the reference of those that compare another run with
    it (a module run in another folder, a killed and resumed run). Read it, never write
    into its results."""
    sys.path.insert(0, str(ROOT / "tests"))
    from checkout import copy_repo, run_smoke

    source = copy_repo(tmp_path_factory.mktemp("checkout"))
    start = time.monotonic()
    done = run_smoke(source)
    return source, done, time.monotonic() - start


@pytest.fixture(scope="session")
def smoke_checkout(smoke_session):
    """The folder of :func:`smoke_session`."""
    return smoke_session[0]


@pytest.fixture(scope="session")
def compiled_kernels(tmp_path_factory):
    """Every kernel of bbstudy.engines.fast compiled into this session's numba cache (or
    loaded from it), once, before the first test marked ``numba``: under a lock that
    both workers share, so that one compiles (about 80 s on an empty cache) and the
    other then loads, as do the commands the tests start, instead of each compiling the
    kernels it runs, side by side."""
    import fcntl  # POSIX, as the DAG tests' /proc

    from bbstudy.engines.fast.warmup import warm_up

    with (tmp_path_factory.getbasetemp().parent / "numba-warm-up.lock").open("a") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        return warm_up()


@pytest.fixture(autouse=True)
def _numba_tests_start_compiled(request):
    if request.node.get_closest_marker("numba"):
        request.getfixturevalue("compiled_kernels")


#: tests that must share one xdist worker: a session fixture too costly to build twice
#: (the smoke DAG, ~95 s) or a server and its package install (PostgreSQL)
WORKER_GROUPS = {"smoke_session": "smoke", "postgres": "postgres"}


def pytest_collection_modifyitems(config, items):
    """`make test` runs on two workers (``-n 2 --dist loadgroup``): each test that uses
    the smoke run, or PostgreSQL, goes to its group's one worker."""
    for item in items:
        for key, group in WORKER_GROUPS.items():
            if key in item.fixturenames or item.get_closest_marker(key):
                item.add_marker(pytest.mark.xdist_group(group))
                break
