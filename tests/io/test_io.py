"""Outputs: atomic writes, provenance, Parquet tables and MCAP logs."""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import jsonschema
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from mcap.reader import make_reader

from bbstudy import __version__
from bbstudy.config import config_hash, load_config
from bbstudy.io import atomic_output
from bbstudy.io import provenance as provenance_module
from bbstudy.io import tables as tables_module
from bbstudy.io.atomic import temp_path_for
from bbstudy.io.mcap_log import (
    PROVENANCE_RECORD,
    RUN_GAP_NS,
    read_mcap_messages,
    read_mcap_summary,
    write_trajectories_mcap,
)
from bbstudy.io.provenance import VERSIONED_PACKAGES, mask_url_password, provenance_metadata
from bbstudy.io.tables import read_table, write_table

ROOT = Path(__file__).resolve().parents[2]

STANDARD_KEYS = {
    "bbstudy.config",
    "bbstudy.config_hash",
    "bbstudy.version",
    "bbstudy.git_commit",
    "bbstudy.git_dirty",
    "bbstudy.lock_sha256",
    "bbstudy.seed",
    "bbstudy.versions",
}


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def sample_frame(n=50):
    k = np.arange(n)
    return pd.DataFrame(
        {
            "run_id": [f"run{i % 3}" for i in k],
            "k": k.astype(np.int64),
            "amplitude": 0.03 + 1e-3 * np.sin(k),
            "apex": 0.5 + 1e-2 * np.cos(k / 3.0),
            "ok": k % 2 == 0,
        }
    )


# ---------------------------------------------------------------------- atomic


def test_atomic_output_success(tmp_path):
    target = tmp_path / "out.txt"
    with atomic_output(target) as tmp:
        assert tmp == tmp_path / f".out.txt.tmp-{os.getpid()}"
        assert tmp.parent == target.parent
        tmp.write_text("hello")
        assert not target.exists()  # nothing at the target until the end
    assert target.read_text() == "hello"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def _write_then_raise(target, text, exc):
    """Write ``text`` through ``atomic_output(target)``, then raise ``exc`` inside its block."""
    with atomic_output(target) as tmp:
        tmp.write_text(text)
        raise exc


def test_atomic_output_leaves_nothing_on_exception(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError, match="interrupted"):
        _write_then_raise(target, "half", RuntimeError("interrupted"))
    assert list(tmp_path.iterdir()) == []


def test_atomic_output_keeps_the_old_file_on_exception(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        _write_then_raise(target, "new, half", KeyboardInterrupt)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_atomic_output_requires_something_written(tmp_path):
    with pytest.raises(FileNotFoundError), atomic_output(tmp_path / "out.txt"):
        pass
    assert list(tmp_path.iterdir()) == []


def test_atomic_output_removes_stale_temps_of_dead_processes(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = temp_path_for(tmp_path / "out.txt", pid=dead.pid)
    stale.write_text("left by a killed run")
    mine = temp_path_for(tmp_path / "out.txt")
    mine.write_text("left by an earlier call of this process")
    with atomic_output(tmp_path / "out.txt") as tmp:
        assert tmp == mine and not tmp.exists()
        tmp.write_text("x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_atomic_output_keeps_temps_of_live_processes(tmp_path):
    live = temp_path_for(tmp_path / "out.txt", pid=os.getppid())
    live.write_text("being written by another process")
    with atomic_output(tmp_path / "out.txt") as tmp:
        tmp.write_text("x")
    assert live.exists()


def test_atomic_output_needs_the_directory(tmp_path):
    with pytest.raises(FileNotFoundError), atomic_output(tmp_path / "missing" / "out.txt"):
        pass


def dead_pid():
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    return dead.pid


def test_atomic_output_removes_stale_temps_of_any_depth(tmp_path):
    dead, live = dead_pid(), os.getppid()
    stale = [
        f".out.txt.tmp-{dead}",
        f"..out.txt.tmp-{dead}.tmp-{dead}",  # a writer's own temp inside the temp (before the fix)
        f"...out.txt.tmp-{dead}.tmp-{dead}.tmp-{dead}",
        f"..out.txt.tmp-{os.getpid()}.tmp-{os.getpid()}",  # an earlier call of this process
    ]
    kept = [
        f"..out.txt.tmp-{live}.tmp-{live}",  # a live process is writing it
        f"..out.txt.tmp-{dead}.tmp-{live}",
        f"..other.txt.tmp-{dead}.tmp-{dead}",  # another target's
        f"..out.txt.tmp-{dead}",  # not a name atomic_output makes (two dots, one suffix)
        f".out.txt.tmp-{dead}.bak",
    ]
    for name in stale + kept:
        (tmp_path / name).write_text("left behind")
    with atomic_output(tmp_path / "out.txt") as tmp:
        tmp.write_text("x")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["out.txt", *kept])


def test_atomic_outputs_do_not_nest_temps(cfg, tmp_path, monkeypatch):
    from bbstudy.stages.common import atomic_outputs

    written = []
    write = tables_module.pq.write_table

    def spy(table, where, **kwargs):
        written.append(Path(where).name)
        write(table, where, **kwargs)

    monkeypatch.setattr(tables_module.pq, "write_table", spy)
    target = tmp_path / "x.parquet"
    with atomic_outputs(target, None) as (tmp, none):
        assert none is None
        write_table(sample_frame(), tmp, cfg)  # a writer given the temp writes it, no temp of its own
        assert sorted(p.name for p in tmp_path.iterdir()) == [f".x.parquet.tmp-{os.getpid()}"]
    assert written == [f".x.parquet.tmp-{os.getpid()}"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.parquet"]
    assert len(read_table(target)[0]) == len(sample_frame())


def _raise_while_writing(target, exc):
    with atomic_output(target) as tmp:
        tmp.write_text("half")
        raise exc(tmp) if callable(exc) else exc


def test_atomic_output_names_the_target_in_os_errors(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(OSError, match="No space") as info:  # pyarrow's: no file named
        _raise_while_writing(target, OSError(28, "No space left on device"))
    assert info.value.filename == str(target)
    with pytest.raises(PermissionError) as info:  # the hidden temp named
        _raise_while_writing(target, lambda tmp: PermissionError(13, "Permission denied", str(tmp)))
    assert info.value.filename == str(target)
    with pytest.raises(OSError, match=r"^disk full$"):  # no errno: its text stays as it is
        _raise_while_writing(target, OSError("disk full"))
    assert list(tmp_path.iterdir()) == []


def test_atomic_outputs_name_no_file_they_cannot_tell(tmp_path):
    from bbstudy.stages.common import atomic_outputs

    with pytest.raises(OSError, match="No space") as info, atomic_outputs(tmp_path / "a.txt", tmp_path / "b.txt"):
        raise OSError(28, "No space left on device")  # which of the two? neither is named
    assert info.value.filename is None
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ provenance


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("postgresql://optuna:s3cret@db:5432/study", "postgresql://optuna:***@db:5432/study"),
        ("postgresql+psycopg2://u:p%40ss;w0rd@h/db", "postgresql+psycopg2://u:***@h/db"),
        ("a=https://x:1@h/ b=redis://y:2@k", "a=https://x:***@h/ b=redis://y:***@k"),
        ("https://host:8080/path?mail=a@b", "https://host:8080/path?mail=a@b"),
        ("https://user@host/path", "https://user@host/path"),
        ("sqlite:///results/optuna.db", "sqlite:///results/optuna.db"),
        ("no url: user:pass@host", "no url: user:pass@host"),
        ("", ""),
    ],
)
def test_mask_url_password(text, expected):
    assert mask_url_password(text) == expected


def test_provenance_keys_and_values(cfg):
    meta = provenance_metadata(cfg, seed=7, extra={"stage": "fig3", "gains": [0.05, 0.1]})
    assert set(meta) == STANDARD_KEYS | {"bbstudy.stage", "bbstudy.gains"}
    assert list(meta) == sorted(meta)
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in meta.items())
    assert json.loads(meta["bbstudy.config"]) == cfg
    assert meta["bbstudy.config"] == json.dumps(cfg, sort_keys=True, separators=(",", ":"))
    assert meta["bbstudy.config_hash"] == config_hash(cfg)
    assert meta["bbstudy.version"] == __version__
    assert meta["bbstudy.seed"] == "7"
    assert re.fullmatch(r"[0-9a-f]{40}|none", meta["bbstudy.git_commit"])
    assert meta["bbstudy.git_dirty"] in ("true", "false", "none")
    assert re.fullmatch(r"[0-9a-f]{64}|none", meta["bbstudy.lock_sha256"])
    versions = json.loads(meta["bbstudy.versions"])
    assert set(versions) == {"python", *VERSIONED_PACKAGES}
    assert versions["python"] == ".".join(map(str, sys.version_info[:3]))
    # the Matsuoka integrator's compiler and the fANOVA evaluator's library are recorded
    assert {"numba", "llvmlite", "scikit-learn"} <= set(versions)
    assert all(v != "none" for v in versions.values()), versions
    assert meta["bbstudy.stage"] == "fig3"
    assert json.loads(meta["bbstudy.gains"]) == [0.05, 0.1]


def test_provenance_is_reproducible(cfg):
    # No timestamp: the same inputs give the same map, also in a fresh process.
    assert provenance_metadata(cfg) == provenance_metadata(copy.deepcopy(cfg))
    assert provenance_metadata(cfg)["bbstudy.seed"] == "none"
    code = (
        "import json; from bbstudy.config import load_config; "
        "from bbstudy.io.provenance import provenance_metadata; "
        "print(json.dumps(provenance_metadata(load_config())))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    fresh, here = json.loads(out), provenance_metadata(cfg)
    # The git state may change between the two processes while someone edits or
    # commits; everything else must be identical.
    git = {"bbstudy.git_commit", "bbstudy.git_dirty"}
    assert {k: v for k, v in fresh.items() if k not in git} == {k: v for k, v in here.items() if k not in git}
    assert set(fresh) == set(here)


def test_provenance_masks_passwords(cfg):
    with_url = copy.deepcopy(cfg)
    with_url["storage"] = "postgresql://optuna:hunter2@db:5432/study"
    meta = provenance_metadata(
        with_url, extra={"storage": "postgresql://optuna:hunter2@db/s", "urls": ["ftp://a:hunter2@b"]}
    )
    assert not any("hunter2" in k or "hunter2" in v for k, v in meta.items())
    assert json.loads(meta["bbstudy.config"])["storage"] == "postgresql://optuna:***@db:5432/study"
    assert meta["bbstudy.storage"] == "postgresql://optuna:***@db/s"
    assert json.loads(meta["bbstudy.urls"]) == ["ftp://a:***@b"]


def test_provenance_extra_cannot_replace_standard_keys(cfg):
    with pytest.raises(ValueError, match="would replace a standard key"):
        provenance_metadata(cfg, extra={"config_hash": "forged"})


def _name(requirement):
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", requirement)[0]).lower()


def test_versioned_packages_are_every_runtime_requirement():
    # Read from pyproject.toml itself, not from the installed metadata the module reads.
    with (ROOT / "pyproject.toml").open("rb") as fh:
        project = tomllib.load(fh)["project"]
    runtime = {_name(r) for r in project["dependencies"]}
    assert runtime <= set(VERSIONED_PACKAGES)
    assert {"numba", "scikit-learn", "llvmlite", "joblib", "threadpoolctl"} <= set(VERSIONED_PACKAGES)
    extras_only = {_name(r) for rs in project["optional-dependencies"].values() for r in rs} - runtime
    assert not extras_only & set(VERSIONED_PACKAGES)  # pytest, ruff, ... are not what computes
    assert list(VERSIONED_PACKAGES) == sorted(set(VERSIONED_PACKAGES))  # a fixed, ordered list


def test_lock_hash_is_the_sha256_of_the_checkout_lock():
    digest = provenance_module.lock_hash()
    if provenance_module.checkout_root() is None:
        assert digest == "none"
    else:
        assert provenance_module.checkout_root() == ROOT
        assert digest == hashlib.sha256((ROOT / "requirements" / "runtime.txt").read_bytes()).hexdigest()


@pytest.fixture
def uncached_provenance():
    cached = (provenance_module.checkout_root, provenance_module.git_info, provenance_module.lock_hash)
    for f in cached:
        f.cache_clear()
    yield
    for f in cached:
        f.cache_clear()


@pytest.mark.parametrize("root", [None, "missing"], ids=["shallow-install", "no-such-folder"])
def test_provenance_of_an_installed_package_has_no_git_and_no_lock(
    cfg, tmp_path, monkeypatch, uncached_provenance, root
):
    monkeypatch.setattr(provenance_module, "_REPO_ROOT", None if root is None else tmp_path / root)
    assert provenance_module.checkout_root() is None
    meta = provenance_metadata(cfg)
    assert (meta["bbstudy.git_commit"], meta["bbstudy.git_dirty"], meta["bbstudy.lock_sha256"]) == ("none",) * 3


# ---------------------------------------------------------------------- tables


def test_write_table_is_byte_identical(cfg, tmp_path):
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    write_table(sample_frame(), a, cfg, seed=3, extra={"stage": "test"})
    write_table(sample_frame(), b, copy.deepcopy(cfg), seed=3, extra={"stage": "test"})
    assert a.read_bytes() == b.read_bytes()
    write_table(sample_frame(), a, cfg, seed=3, extra={"stage": "test"})  # overwrite
    assert a.read_bytes() == b.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.parquet", "b.parquet"]


def test_write_table_bytes_depend_on_the_config(cfg, tmp_path):
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    write_table(sample_frame(), a, cfg)
    write_table(sample_frame(), b, load_config(overrides=["ball.mass=0.06"]))
    assert a.read_bytes() != b.read_bytes()


def test_table_round_trip(cfg, tmp_path):
    path = tmp_path / "t.parquet"
    df = sample_frame()
    write_table(df, path, cfg, seed=11, extra={"engine": "map"})
    back, prov = read_table(path)
    pd.testing.assert_frame_equal(back, df, check_dtype=False)
    assert back["k"].dtype == np.int64 and back["amplitude"].dtype == np.float64 and back["ok"].dtype == bool
    assert np.array_equal(back["amplitude"].to_numpy(), df["amplitude"].to_numpy())  # bit-exact
    assert set(prov) == STANDARD_KEYS | {"bbstudy.engine"}
    assert prov["bbstudy.config"] == cfg
    assert prov["bbstudy.config_hash"] == config_hash(cfg) == config_hash(prov["bbstudy.config"])
    assert prov["bbstudy.seed"] == "11"
    assert prov["bbstudy.engine"] == "map"
    assert set(prov["bbstudy.versions"]) == {"python", *VERSIONED_PACKAGES}


def test_table_keeps_pandas_metadata_and_settings(cfg, tmp_path):
    path = tmp_path / "t.parquet"
    write_table(sample_frame(), path, cfg)
    pf = pq.ParquetFile(path)
    assert b"pandas" in pf.schema_arrow.metadata
    assert pf.metadata.row_group(0).column(0).compression == "ZSTD"


def test_table_masks_passwords_in_the_file(cfg, tmp_path):
    path = tmp_path / "t.parquet"
    write_table(sample_frame(), path, cfg, extra={"storage": "postgresql://u:hunter2@db/s"})
    assert b"hunter2" not in path.read_bytes()
    assert read_table(path)[1]["bbstudy.storage"] == "postgresql://u:***@db/s"


def test_failed_table_write_leaves_no_file(cfg, tmp_path, monkeypatch):
    def broken(table, where, **kwargs):
        with Path(where).open("wb") as fh:
            fh.write(b"PAR1 half a file")
        raise OSError("disk full")

    monkeypatch.setattr(tables_module.pq, "write_table", broken)
    with pytest.raises(OSError, match="disk full"):
        write_table(sample_frame(), tmp_path / "t.parquet", cfg)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------ MCAP


def trajectory(run_id, n, t0=0.0, cpg=False):
    t = t0 + np.linspace(0.0, 1.0, n)
    traj = {
        "run_id": run_id,
        "t": t,
        "x_b": 0.5 + 0.1 * np.sin(7 * t),
        "v_b": 0.7 * np.cos(7 * t),
        "x_r": 0.03 * np.sin(5 * t),
        "v_r": 0.15 * np.cos(5 * t),
        "x_u": 0.03 * np.sin(5 * t + 0.01),
        "v_u": 0.15 * np.cos(5 * t + 0.01),
        "in_contact": (t % 0.5) < 0.025,
        # deliberately not in time order
        "events": [
            {"t": t0 + 0.5, "kind": "contact_start", "bounce": 1, "v_rel": -2.5},
            {"t": t0 + 0.25, "kind": "apex", "bounce": 0, "height": 0.51},
            {"t": t0 + 0.525, "kind": "contact_end", "bounce": 1, "v_rel": 1.9, "note": "separation"},
        ],
    }
    if cpg:
        traj["cpg"] = {"zeta": np.sin(3 * t), "u1": np.cos(3 * t)}
    return traj


@pytest.fixture
def trajectories():
    return [trajectory("map_start0", 101), trajectory("ode_start1", 57, t0=0.013, cpg=True)]


def test_mcap_round_trip(cfg, tmp_path, trajectories):
    path = tmp_path / "log.mcap"
    write_trajectories_mcap(path, trajectories, cfg, seed=5, extra={"engine": "ode"})
    summary = read_mcap_summary(path)
    expected = {}
    for j, tr in enumerate(trajectories):
        n = len(tr["t"])
        expected[f"/{tr['run_id']}/ball"] = n
        expected[f"/{tr['run_id']}/racket"] = n
        expected[f"/{tr['run_id']}/events"] = len(tr["events"])
        expected[f"/{tr['run_id']}/scene"] = n + (j < len(trajectories) - 1)  # + the clearing at the next run
        if "cpg" in tr:
            expected[f"/{tr['run_id']}/cpg"] = n
    assert summary["message_counts"] == dict(sorted(expected.items()))
    assert summary["message_count"] == sum(expected.values())
    assert set(summary["metadata"]) == {PROVENANCE_RECORD}
    prov = summary["provenance"]
    assert prov["bbstudy.config"] == cfg
    assert prov["bbstudy.config_hash"] == config_hash(cfg)
    assert prov["bbstudy.seed"] == "5" and prov["bbstudy.engine"] == "ode"
    assert summary["metadata"][PROVENANCE_RECORD] == provenance_metadata(cfg, 5, {"engine": "ode"})

    # Stored order: nondecreasing log time over the whole file, hence per topic.
    stored = read_mcap_messages(path)
    times = [m.log_time for m in stored]
    assert times == sorted(times)
    for topic, count in expected.items():
        msgs = read_mcap_messages(path, topic)
        assert len(msgs) == count
        lt = [m.log_time for m in msgs]
        assert all(a <= b for a, b in itertools.pairwise(lt))
        assert [m.sequence for m in msgs] == list(range(len(msgs)))
        assert all(m.publish_time == m.log_time for m in msgs)

    # Own time base per run: the first at 0, the second 2 s later (whole seconds, at
    # least 1 s after the first ends at 1 s); the simulation time stays in t.
    offset = 2_000_000_000
    assert summary["time_offsets"] == {"map_start0": 0, "ode_start1": offset}
    tr = trajectories[1]
    ball = read_mcap_messages(path, "/ode_start1/ball")
    assert [m.log_time for m in ball] == [offset + round(t * 1e9) for t in tr["t"]]
    assert np.array_equal([m.data["x"] for m in ball], tr["x_b"])  # JSON floats are exact
    assert np.array_equal([m.data["t"] for m in ball], tr["t"])
    first = ball[0].data["timestamp"]
    assert first == {"sec": 2, "nsec": 13_000_000}
    racket = read_mcap_messages(path, "/ode_start1/racket")
    assert [m.data["in_contact"] for m in racket] == [bool(b) for b in tr["in_contact"]]
    assert np.array_equal([m.data["v_ref"] for m in racket], tr["v_u"])
    events = read_mcap_messages(path, "/ode_start1/events")
    assert [m.data["kind"] for m in events] == ["apex", "contact_start", "contact_end"]
    assert events[2].data["note"] == "separation" and events[2].data["v_rel"] == 1.9
    cpg = read_mcap_messages(path, "/ode_start1/cpg")
    assert np.array_equal([m.data["zeta"] for m in cpg], tr["cpg"]["zeta"])


def test_mcap_channels_have_json_schemas_that_the_messages_satisfy(cfg, tmp_path, trajectories):
    # (the viewers' stricter rules: test_mcap_viewers.py)
    path = tmp_path / "log.mcap"
    write_trajectories_mcap(path, trajectories, cfg)
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        for channel in summary.channels.values():
            encodings = (channel.message_encoding, summary.schemas[channel.schema_id].encoding)
            assert encodings == (("protobuf",) * 2 if channel.topic.endswith("/scene") else ("json", "jsonschema"))
        count = 0
        for schema, channel, message in reader.iter_messages():
            count += 1
            if channel.message_encoding != "json":
                continue
            spec = json.loads(schema.data)
            jsonschema.Draft202012Validator.check_schema(spec)
            jsonschema.validate(json.loads(message.data), spec)
        assert count == summary.statistics.message_count
        assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)


def test_mcap_is_byte_identical(cfg, tmp_path, trajectories):
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_trajectories_mcap(a, trajectories, cfg, extra={"x": 1})
    write_trajectories_mcap(b, copy.deepcopy(trajectories), copy.deepcopy(cfg), extra={"x": 1})
    assert a.read_bytes() == b.read_bytes()


def test_mcap_without_cpg_has_no_cpg_topic(cfg, tmp_path):
    path = tmp_path / "log.mcap"
    write_trajectories_mcap(path, [trajectory("r", 10)], cfg)
    assert sorted(read_mcap_summary(path)["message_counts"]) == ["/r/ball", "/r/events", "/r/racket", "/r/scene"]


def test_mcap_non_finite_values_are_left_out(cfg, tmp_path):
    tr = trajectory("r", 5)
    tr["x_b"][2] = np.nan
    tr["v_u"][3] = np.inf
    tr["events"][0]["v_rel"] = np.nan
    path = tmp_path / "log.mcap"
    write_trajectories_mcap(path, [tr], cfg)
    ball = [m.data for m in read_mcap_messages(path, "/r/ball")]
    assert "x" not in ball[2] and ball[2]["v"] == tr["v_b"][2] and all("x" in b for i, b in enumerate(ball) if i != 2)
    assert "v_ref" not in read_mcap_messages(path, "/r/racket")[3].data
    events = {m.data["kind"]: m.data for m in read_mcap_messages(path, "/r/events")}
    assert "v_rel" not in events["contact_start"] and events["contact_end"]["v_rel"] == 1.9
    # nowhere, schemas included: the only nulls are the config's own values (actuator.max)
    assert path.read_bytes().count(b"null") == json.dumps(cfg).count("null")
    scene = read_mcap_messages(path, "/r/scene")[2].data  # the ball is deleted, not drawn
    assert [e["id"] for e in scene["entities"]] == ["racket", "reference"]
    assert scene["deletions"] == [{"timestamp": scene["entities"][0]["timestamp"], "id": "ball"}]  # MATCHING_ID: 0


def test_mcap_runs_follow_one_another(cfg, tmp_path):
    trs = [trajectory("a", 20), trajectory("b", 30, t0=0.4), trajectory("c", 5, t0=3.2)]
    trs[1]["events"].append({"t": 3.7, "kind": "failure", "bounce": 2, "reason": "diverged"})  # ends the run
    path = tmp_path / "log.mcap"
    write_trajectories_mcap(path, trs, cfg)
    offsets = read_mcap_summary(path)["time_offsets"]
    assert offsets == {"a": 0, "b": 2_000_000_000, "c": 7_000_000_000}  # ends 1.0 s and 2 + 3.7 s
    spans = {}
    for m in read_mcap_messages(path):
        run = m.topic.split("/")[1]
        lo, hi = spans.get(run, (m.log_time, m.log_time))
        spans[run] = (min(lo, m.log_time), max(hi, m.log_time))
        if "t" in m.data:
            assert m.log_time == offsets[run] + round(m.data["t"] * 1e9)
    # each run's messages end at least RUN_GAP_NS before the next run starts (the clearing
    # SceneUpdate of a run is logged at the next run's start)
    assert spans["a"][1] == offsets["b"] and spans["b"][1] == offsets["c"]
    for run, nxt in (("a", "b"), ("b", "c")):
        last_data = max(m.log_time for m in read_mcap_messages(path, f"/{run}/ball"))
        assert last_data + RUN_GAP_NS <= offsets[nxt]
    clear = read_mcap_messages(path, "/a/scene")[-1]
    assert clear.log_time == offsets["b"] and clear.data == {
        "deletions": [{"timestamp": "1970-01-01T00:00:02Z", "type": "ALL"}]
    }


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda tr: tr.update(x_b=tr["x_b"][:-1]), "x_b has shape"),
        (lambda tr: tr.update(t=tr["t"] - 1.0), "must be finite and >= 0"),
        (lambda tr: tr["events"].append({"t": 0.1, "kind": "bounce", "bounce": 0}), "is not one of"),
        (lambda tr: tr["events"].append({"t": 0.1, "kind": "apex", "bounce": 1.5}), "must be an integer"),
        (lambda tr: tr.update(run_id=""), "must be a non-empty string"),
    ],
    ids=["shape", "negative-time", "event-kind", "event-bounce", "run-id"],
)
def test_mcap_rejects_malformed_trajectories_and_writes_nothing(cfg, tmp_path, mutate, message):
    tr = trajectory("r", 10)
    mutate(tr)
    with pytest.raises(ValueError, match=message):
        write_trajectories_mcap(tmp_path / "log.mcap", [tr], cfg)
    assert list(tmp_path.iterdir()) == []


def test_mcap_rejects_duplicate_run_ids(cfg, tmp_path):
    with pytest.raises(ValueError, match="twice"):
        write_trajectories_mcap(tmp_path / "log.mcap", [trajectory("r", 3), trajectory("r", 3)], cfg)
    assert list(tmp_path.iterdir()) == []
