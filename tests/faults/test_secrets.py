"""A storage password never appears in output, logs or provenance (issue 13).

Whatever the URL form (the password in the userinfo or in the query, holding ``/``,
``@`` or percent-escapes, the ``postgresql+psycopg2`` driver) and for ``$PGPASSWORD``:
the secret is in none of stdout, stderr, the log records, or the bytes of any file
written (Parquet metadata included). The failing cases use 127.0.0.1 on a closed port (no
server); the runs that write tables open the "database" as a journal file instead; one
case runs against the PostgreSQL server of ``tests/postgres.py``.
"""

from __future__ import annotations

import functools
import json
import logging
import os
import socket
import sys
from pathlib import Path
from urllib.parse import quote

import optuna
import pytest

from bbstudy.cli import main
from bbstudy.config import load_config
from bbstudy.io.provenance import mask_url_password, provenance_metadata, register_secret
from bbstudy.io.tables import read_table
from bbstudy.studies import sensitivity as sens

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard
from postgres import PostgresServer

SECRET = "Zq7secretXk2"  # distinctive: found only where it leaked
SLASHED = ("Pw1slashA", "Pw1slashB")  # the password is "Pw1slashA/Pw1slashB"
AT = ("Pw2atHeadQ", "Pw2atTailR")  # "Pw2atHeadQ@Pw2atTailR"
ESCAPED = "Pe3@:/?#% &x"  # written percent-escaped in the URL


def closed_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# name: (URL for a port, $PGPASSWORD or None, the strings that must appear nowhere)
FORMS = {
    "userinfo": (lambda p: f"postgresql://alice:{SECRET}@127.0.0.1:{p}/bb", None, [SECRET]),
    "query": (lambda p: f"postgresql://alice@127.0.0.1:{p}/bb?password={SECRET}", None, [SECRET]),
    "query, second parameter": (
        lambda p: f"postgresql://alice@127.0.0.1:{p}/bb?sslmode=disable&password={SECRET}",
        None,
        [SECRET],
    ),
    "unescaped /": (lambda p: f"postgresql://alice:{'/'.join(SLASHED)}@127.0.0.1:{p}/bb", None, list(SLASHED)),
    "unescaped @": (lambda p: f"postgresql://alice:{'@'.join(AT)}@127.0.0.1:{p}/bb", None, list(AT)),
    "percent-escaped": (
        lambda p: f"postgresql://alice:{quote(ESCAPED, safe='')}@127.0.0.1:{p}/bb",
        None,
        [ESCAPED, quote(ESCAPED, safe=""), "Pe3@"],
    ),
    "psycopg2 driver": (lambda p: f"postgresql+psycopg2://alice:{SECRET}@127.0.0.1:{p}/bb", None, [SECRET]),
    "PGPASSWORD": (lambda p: f"postgresql://alice@127.0.0.1:{p}/bb", SECRET, [SECRET]),
}


def leaks(secrets, *texts, folder=None):
    """The secrets found in the texts and in the bytes of the files under ``folder``."""
    found = [(s, "output") for s in secrets for t in texts if s in t]
    if folder is not None:
        for path in Path(folder).rglob("*"):
            if path.is_file():
                data = path.read_bytes()
                found += [(s, str(path)) for s in secrets if s.encode() in data]
    return found


@pytest.fixture(autouse=True)
def no_pgpassword(monkeypatch):
    monkeypatch.delenv("PGPASSWORD", raising=False)


# ------------------------------------------------------------------ the masking itself


@pytest.mark.parametrize("form", list(FORMS))
def test_mask_url_password_hides_every_form(form, monkeypatch):
    url_of, env, secrets = FORMS[form]
    if env is not None:
        monkeypatch.setenv("PGPASSWORD", env)
    url = url_of(5432)
    for text in (url, f"--storage = {url!r}: cannot open", json.dumps({"storage": url}), f"<{url}>"):
        masked = mask_url_password(text)
        assert not leaks(secrets, masked), masked
        assert "127.0.0.1:5432/bb" in masked  # the rest stays readable
    if env is None:
        assert mask_url_password(url).count("***") == 1


def test_a_storage_password_is_masked_wherever_it_is_echoed(tmp_path):
    # what a driver prints of a URL whose password holds an "@": the part after it, as a host
    with pytest.raises(sens.StorageError):
        sens.parse_storage(f"postgresql://alice:{'@'.join(AT)}@127.0.0.1:1/bb", tmp_path)
    echoed = f'could not translate host name "{AT[1]}@127.0.0.1" to address'
    assert AT[1] not in mask_url_password(echoed)
    register_secret("Rg4registered")
    assert mask_url_password("x Rg4registered y") == "x *** y"
    assert mask_url_password("short pw stays") == "short pw stays"  # too short to mask as bare text
    # a URL in a message is masked, but what it shows is no secret of anybody's
    assert mask_url_password("expected postgresql://user:password@host/db") == "expected postgresql://user:***@host/db"
    assert mask_url_password("the password is wrong") == "the password is wrong"


def test_pgpassword_is_masked_in_every_text_and_provenance_stays_json(monkeypatch):
    monkeypatch.setenv("PGPASSWORD", "Pg5envSecret")
    assert mask_url_password("connecting with Pg5envSecret") == "connecting with ***"
    cfg = load_config(overrides=["run=withPg5envSecret"])
    meta = provenance_metadata(cfg, extra={"note": "Pg5envSecret", "values": ["Pg5envSecret"]})
    assert not leaks(["Pg5envSecret"], *meta.keys(), *meta.values())
    assert json.loads(meta["bbstudy.config"])["run"] == "with***"
    # a secret that is also part of a number: the config stays valid JSON
    monkeypatch.setenv("PGPASSWORD", "2345")
    meta = provenance_metadata(load_config(overrides=["ball.mass=0.12345", "run=r2345"]))
    assert json.loads(meta["bbstudy.config"])["run"] == "r***"
    assert json.loads(meta["bbstudy.config"])["ball"]["mass"] == 0.12345


# ------------------------------------------------------------------ the command line


@pytest.mark.cli
@pytest.mark.parametrize("form", list(FORMS))
def test_a_storage_that_fails_shows_no_secret(form, tmp_path):
    url_of, env, secrets = FORMS[form]
    environment = {k: v for k, v in os.environ.items() if k != "PGPASSWORD"}
    if env is not None:
        environment["PGPASSWORD"] = env
    out = tmp_path / "out"
    done = watched.run(
        [sys.executable, "-m", "bbstudy", "sensitivity", "--storage", url_of(closed_port()), "--out-dir", str(out)],
        capture_output=True,
        text=True,
        env=environment,
        cwd=tmp_path,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("bbstudy: error: --storage = "), done.stderr
    expected = "unescaped '@'" if form == "unescaped @" else "cannot open the storage (OperationalError: "
    assert expected in done.stderr
    assert not leaks(secrets, done.stdout, done.stderr, folder=tmp_path)
    assert not out.exists()


@pytest.mark.parametrize("form", [f for f in FORMS if f != "unescaped @"])
def test_a_whole_run_shows_no_secret(form, tmp_path, monkeypatch, capsys, caplog, symbolic_map):
    """The run on a "database" (a journal file standing in for the server): the tables'
    provenance, stdout, stderr and the log records hold no secret."""
    url_of, env, secrets = FORMS[form]
    if env is not None:
        monkeypatch.setenv("PGPASSWORD", env)
    fake = tmp_path / "database.log"
    monkeypatch.setattr(
        sens.storage,
        "_open_rdb",
        lambda spec: optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(fake))),
    )
    monkeypatch.setattr(
        sens, "export_tables", functools.partial(sens.export_tables, points=3, samples=4, grid_points=3)
    )
    caplog.set_level(logging.DEBUG)
    url = url_of(closed_port())
    out = tmp_path / "out"
    args = ["sensitivity", "--storage", url, "--trials", "4", "--out-dir", str(out)]
    assert main([*args, "--cache", str(symbolic_map.path.parent), "--set", "sensitivity.startup_trials=2"]) == 0
    printed = capsys.readouterr()
    assert "trials: 4 of 4" in printed.out
    assert not leaks(secrets, printed.out, printed.err, caplog.text, folder=tmp_path)
    _, prov = read_table(out / "trials.parquet")
    assert prov["bbstudy.storage"] == mask_url_password(url)
    if env is None:
        assert "***" in prov["bbstudy.storage"] and "***" in printed.out


def test_an_unescaped_at_is_refused_before_connecting(tmp_path, capsys):
    out = tmp_path / "out"
    assert (
        main(["sensitivity", "--storage", f"postgresql://alice:{'@'.join(AT)}@localhost/bb", "--out-dir", str(out)])
        == 2
    )
    err = capsys.readouterr().err
    assert "write it as %40" in err and not leaks(AT, err) and not out.exists()
    with pytest.raises(sens.StorageError, match="unescaped '@'"):
        sens.parse_storage(f"postgresql://alice:{'@'.join(AT)}@localhost/bb", tmp_path)
    # escaped, it is a password like any other
    spec = sens.parse_storage(f"postgresql://alice:{quote('@'.join(AT))}@localhost/bb", tmp_path)
    assert spec.kind == "rdb" and not leaks(AT, str(spec), repr(spec))


# ------------------------------------------------------------------ a real server


@pytest.fixture(scope="module")
def postgres():
    server = PostgresServer()
    try:
        yield server
    finally:
        server.stop()


@pytest.mark.postgres
@pytest.mark.slow
@pytest.mark.cli
@pytest.mark.parametrize("form", ["query", "PGPASSWORD"])
def test_a_run_on_postgres_shows_no_secret(postgres, tmp_path, symbolic_map, form):
    base = f"postgresql://{postgres.user}@127.0.0.1:{postgres.port}/{postgres.database}"
    environment = {k: v for k, v in os.environ.items() if k != "PGPASSWORD"}
    if form == "query":
        url = f"{base}?password={quote(postgres.password)}"
    else:
        url = base
        environment["PGPASSWORD"] = postgres.password
    out = tmp_path / "out"
    done = watched.run(
        [
            sys.executable,
            "-m",
            "bbstudy",
            "sensitivity",
            "--storage",
            url,
            "--trials",
            "4",
            "--out-dir",
            str(out),
            "--cache",
            str(symbolic_map.path.parent),
            "--set",
            f"run=secret-{form.lower()}",
            "--set",
            "sensitivity.startup_trials=2",
        ],
        capture_output=True,
        text=True,
        env=environment,
        cwd=tmp_path,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert (out / "trials.parquet").is_file() and "trials: 4 of 4" in done.stdout
    assert not leaks([postgres.password], done.stdout, done.stderr, folder=tmp_path)


@pytest.mark.parametrize("error", [OSError, RuntimeError])
def test_an_error_line_of_the_cli_masks_a_password_in_its_message(error, monkeypatch, capsys):
    """An OSError or an unexpected exception whose text holds a storage URL (a driver's
    message echoing it) is one line without the password."""
    url = f"postgresql://alice:{SECRET}@127.0.0.1:1/bb"

    def fail(args):
        raise error(f"could not connect to {url}")

    monkeypatch.delenv("BBSTUDY_DEBUG", raising=False)
    from bbstudy import cli

    monkeypatch.setattr(cli, "build_parser", lambda: _parser_running(fail))
    assert main(["simulate"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and SECRET not in err and "127.0.0.1" in err


def _parser_running(run):
    import argparse

    parser = argparse.ArgumentParser()
    parser.add_argument("command")
    parser.set_defaults(_run=run)
    return parser
