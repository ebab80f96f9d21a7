"""Fuzz suite of the bad-input contract: generated bad configs and command lines.

Every generated input is one the config or the command line must reject; the contract
is exit code 2, exactly one line on stderr, no traceback, nothing on stdout and no file
left behind (the command runs in an empty folder, with its caches there too). The
examples are derandomized: every run tries the same ones, so CI is not flaky, and a
failure prints the input that broke the contract.
"""

from __future__ import annotations

import contextlib
import copy
import io
import os
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from bbstudy.cli import main
from bbstudy.config import DEFAULT_CONFIG_PATH, ConfigError, apply_overrides, load_config, validate_config

FUZZ = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,  # no .hypothesis/ folder in the checkout
    suppress_health_check=[HealthCheck.too_slow],
)

DEFAULT = yaml.safe_load(DEFAULT_CONFIG_PATH.read_text())
DEFAULT_TEXT = DEFAULT_CONFIG_PATH.read_text()


def leaves(node, path=()):
    """Dotted paths of every scalar of a config."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from leaves(value, (*path, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from leaves(value, (*path, i))
    else:
        yield path


LEAVES = sorted(leaves(DEFAULT), key=lambda p: tuple(map(str, p)))
SECTIONS = sorted(k for k, v in DEFAULT.items() if isinstance(v, dict))

# Commands that read a config, and the arguments each needs besides it; the --out of a
# command goes into the scratch folder (it must stay empty).
COMMANDS = {
    "simulate": ["--out", "bounces.parquet"],
    "fixed-point": ["--json"],
    "eigen-sweep": ["--out", "eigen.parquet"],
    "perturb": ["--out", "perturbation.parquet"],
    "stability-region": ["--out", "region.parquet"],
    "floquet": ["--out", "floquet.parquet"],
    "sensitivity": ["--out-dir", "sensitivity"],
    "claims": ["--run", "smoke", "--results", "results"],
    "runs": ["--results", "results"],
}

HOSTILE = st.one_of(
    st.sampled_from([float("nan"), float("inf"), float("-inf"), None, True, [], {}]),
    st.integers(min_value=10**309, max_value=10**400),
    st.integers(max_value=-(10**309)),
    st.text(min_size=1, max_size=30),
    st.text(min_size=2000, max_size=3000),
    st.lists(st.floats(allow_nan=True), min_size=1, max_size=3),
    st.dictionaries(st.text(min_size=1, max_size=5), st.integers(), min_size=1, max_size=2),
    st.floats(max_value=-1e-300),
)


def set_at(cfg, path, value):
    node = cfg
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value


def rejected(cfg=None, overrides=()) -> bool:
    """Whether the default config (or ``cfg``) with ``overrides`` is bad input."""
    try:
        validate_config(apply_overrides(DEFAULT if cfg is None else cfg, overrides))
    except ConfigError:
        return True
    return False


@contextlib.contextmanager
def scratch_folder():
    """An empty current folder holding every cache, and the environment restored after."""
    before = Path.cwd(), os.environ.get("BBSTUDY_CACHE_DIR")
    with tempfile.TemporaryDirectory() as folder:
        os.chdir(folder)
        os.environ["BBSTUDY_CACHE_DIR"] = str(Path(folder) / "cache")
        try:
            yield Path(folder)
        finally:
            os.chdir(before[0])
            if before[1] is None:
                os.environ.pop("BBSTUDY_CACHE_DIR", None)
            else:
                os.environ["BBSTUDY_CACHE_DIR"] = before[1]


def assert_contract(argv: list[str], folder: Path, keep: set[str] = frozenset()) -> None:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)  # an exception here is the traceback a user would see
    message = err.getvalue()
    assert code == 2, (argv, code, message)
    assert message.count("\n") == 1 and message.endswith("\n"), (argv, message)
    assert "Traceback" not in message
    assert len(message) < 700, message  # values are cut, not echoed whole
    assert out.getvalue() == "", (argv, out.getvalue())
    # Caches are not output: numba may set up its cache folder when a command imports
    # the fast engine, before the config is read.
    left = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()} - set(keep)
    assert not [name for name in left if not name.startswith("cache/")], (argv, left)


@FUZZ
@given(path=st.sampled_from(LEAVES), value=HOSTILE, command=st.sampled_from(sorted(COMMANDS)))
def test_a_hostile_value_in_a_config_file(path, value, command):
    cfg = copy.deepcopy(DEFAULT)
    set_at(cfg, path, value)
    assume(rejected(cfg))
    with scratch_folder() as folder:
        (folder / "bad.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
        assert_contract([command, "--config", "bad.yaml", *COMMANDS[command]], folder, keep={"bad.yaml"})


@FUZZ
@given(
    path=st.sampled_from(LEAVES),
    text=st.one_of(
        st.sampled_from([".nan", "-.inf", "9" * 400, "[1, 2", "{a: 1, a: 2}", "&x 1", "*x", "'", "\x00", "null"]),
        st.text(alphabet=st.characters(codec="utf-8"), min_size=1, max_size=40),
    ),
    command=st.sampled_from(sorted(COMMANDS)),
)
def test_a_hostile_set_override(path, text, command):
    key = ".".join(map(str, path))
    assume(rejected(overrides=[f"{key}={text}"]))  # a value the config accepts is not bad input
    with scratch_folder() as folder:
        assert_contract([command, "--set", f"{key}={text}", *COMMANDS[command]], folder)


@FUZZ
@given(
    key=st.one_of(
        st.text(alphabet="abcdefghij_.", min_size=1, max_size=20),
        st.builds(lambda s, k: f"{s}.{k}", st.sampled_from(SECTIONS), st.text(min_size=1, max_size=10)),
        st.just("k" * 100_000),
    ),
    command=st.sampled_from(sorted(COMMANDS)),
)
def test_an_unknown_override_key(key, command):
    assume(rejected(overrides=[f"{key}=1"]))
    with scratch_folder() as folder:
        assert_contract([command, "--set", f"{key}=1", *COMMANDS[command]], folder)


def mutate(text: str, data) -> str:
    """A config text with one edit of the kinds people (and corruption) make."""
    lines = text.splitlines(keepends=True)
    i = data.draw(st.integers(0, len(lines) - 1))
    kind = data.draw(st.sampled_from(["duplicate", "indent", "garbage", "truncate", "tab", "alias"]))
    if kind == "duplicate":
        lines.insert(i, lines[i])
    elif kind == "indent":
        lines[i] = "   " + lines[i]
    elif kind == "garbage":
        lines[i] = data.draw(st.text(min_size=1, max_size=20)) + lines[i]
    elif kind == "truncate":
        return text[: data.draw(st.integers(1, len(text) - 1))]
    elif kind == "tab":
        lines[i] = "\t" + lines[i]
    else:
        lines.insert(i, "x: &a [1]\ny: *a\n")
    return "".join(lines)


@FUZZ
@given(data=st.data())
def test_a_damaged_config_file(data):
    text = mutate(DEFAULT_TEXT, data)
    with scratch_folder() as folder:
        (folder / "bad.yaml").write_text(text, encoding="utf-8")
        try:
            load_config(folder / "bad.yaml")
        except ConfigError:
            pass
        else:
            assume(False)  # an edit that kept the config valid (a comment line doubled)
        assert_contract(["fixed-point", "--config", "bad.yaml", "--json"], folder, keep={"bad.yaml"})


BAD_OPTIONS = st.one_of(
    st.tuples(st.just("--bounces"), st.sampled_from(["0", "-3", "1.5", "x", "9" * 400, ""])),
    st.tuples(st.just("--starts"), st.sampled_from(["-1,0", "1,2", "a,b,c", ",,", "nan,0,1", "1,2,3,4", ""])),
    st.tuples(st.just("--model"), st.text(alphabet="xyz-", min_size=1, max_size=8)),
    st.tuples(st.just("--engine"), st.text(alphabet="xyz-", min_size=1, max_size=8)),
    st.tuples(st.just("--config"), st.sampled_from(["absent.yaml", ".", "/dev/null/x"])),
    st.tuples(st.just("--bogus-option"), st.just("1")),
    st.tuples(st.just("--set"), st.sampled_from(["noequals", "=1", "a..b=1", ".=1"])),
)


@FUZZ
@given(option=BAD_OPTIONS)
def test_a_bad_simulate_option(option):
    with scratch_folder() as folder:
        assert_contract(["simulate", *option, "--out", "bounces.parquet"], folder)


@FUZZ
@given(
    option=st.one_of(
        st.tuples(st.just("--trials"), st.sampled_from(["0", "-1", "x", "1e3", "9" * 400])),
        st.tuples(st.just("--workers"), st.sampled_from(["0", "-2", "two"])),
        st.tuples(st.just("--worker-index"), st.sampled_from(["-1", "x"])),
        st.tuples(st.just("--storage"), st.sampled_from(["sqlite:///x.db", "mysql://a@b/c", "postgresql://", "::"])),
    )
)
def test_a_bad_sensitivity_option(option):
    with scratch_folder() as folder:
        assert_contract(["sensitivity", *option, "--out-dir", "sensitivity"], folder)


@pytest.mark.parametrize("argv", [[], ["no-such-command"], ["simulate", "--out"]])
def test_bad_command_lines(argv):
    with scratch_folder() as folder:
        assert_contract(argv, folder)
