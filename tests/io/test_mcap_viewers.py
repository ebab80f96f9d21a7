"""The MCAP logs open in Foxglove and Lichtblick: every channel decodes under their rules.

JSON channels: the viewers read a JSON Schema with their own parser (Lichtblick's and
Foxglove's ``parseJsonSchema``), which accepts an object's fields only with ONE plain
``type`` each (``boolean``, ``string``, ``number``, ``integer``, ``object``, ``array``
of those) or a ``oneOf`` of numeric constants; a union such as ``["number", "null"]``, a
``null`` type or a field without a type stops the channel from loading.
:func:`viewer_schema_errors` applies those rules; each message is then validated against
its schema (Draft 2020-12, no undeclared fields), so a ``null`` where a number is
declared fails too.

Protobuf channels: each message is decoded with a class built from the schema's own
FileDescriptorSet (a fresh descriptor pool, as a viewer does), never from the installed
``foxglove_schemas_protobuf`` module, and its fields are checked.
"""

from __future__ import annotations

import copy
import itertools
import json
import math

import jsonschema
import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from bbstudy.config import load_config
from bbstudy.io.mcap_log import SCENE_FRAME, read_mcap_summary, write_trajectories_mcap
from bbstudy.studies import experiments

# ----------------------------------------------------------------- the viewers' rules

_SCALARS = ("boolean", "number", "integer")


def viewer_schema_errors(schema: dict, where: str = "") -> list[str]:
    """What the viewers' JSON Schema parser would reject in ``schema`` (empty: loads)."""
    name = where or "<root>"
    if schema.get("type") != "object":
        return [f"{name}: expected type 'object', got {schema.get('type')!r}"]
    properties = schema.get("properties")
    if not isinstance(properties, dict):
        return [f"{name}: an object needs 'properties'"]
    errors = []
    for field, spec in properties.items():
        path = f"{where}.{field}" if where else field
        if "oneOf" in spec:
            if not all(isinstance(alt.get("const"), (int, float)) for alt in spec["oneOf"]):
                errors.append(f"{path}: oneOf alternatives must be numeric constants")
            continue
        errors += _field_errors(spec, path)
    return errors


def _field_errors(spec: dict, path: str) -> list[str]:
    kind = spec.get("type")
    if isinstance(kind, list):
        return [f"{path}: union type {kind!r}"]
    if kind in _SCALARS:
        return []
    if kind == "string":
        encoding = spec.get("contentEncoding")
        return [] if encoding in (None, "base64") else [f"{path}: contentEncoding {encoding!r}"]
    if kind == "object":
        return viewer_schema_errors(spec, path)
    if kind == "array":
        items = spec.get("items") or {}
        item = items.get("type")
        if item == "object":
            return viewer_schema_errors(items, path + "[]")
        if item in _SCALARS or (item == "string" and "contentEncoding" not in items):
            return []
        return [f"{path}[]: unsupported item type {item!r}"]
    return [f"{path}: unsupported type {kind!r}"]  # null, or no type at all


def _closed(schema: dict) -> dict:
    """``schema`` with ``additionalProperties: false`` on every object: no undeclared field."""
    schema = copy.deepcopy(schema)
    stack = [schema]
    while stack:
        node = stack.pop()
        if node.get("type") == "object":
            node["additionalProperties"] = False
            stack.extend(node.get("properties", {}).values())
        if node.get("type") == "array" and isinstance(node.get("items"), dict):
            stack.append(node["items"])
    return schema


def check_json_channel(schema_data: bytes, messages: list[bytes]) -> None:
    """Raise if the schema does not load in the viewers or a message does not satisfy it."""
    schema = json.loads(schema_data)
    errors = viewer_schema_errors(schema)
    if errors:
        raise ValueError("; ".join(errors))
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(_closed(schema))
    for data in messages:
        validator.validate(json.loads(data))


def protobuf_class(schema_name: str, schema_data: bytes):
    """The message class of a protobuf schema, from its FileDescriptorSet alone."""
    pool = descriptor_pool.DescriptorPool()  # not the default pool the installed module fills
    for file in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file:
        pool.Add(file)  # fails unless every dependency came before
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


# ------------------------------------------------------------------------ the logs


@pytest.fixture(scope="module")
def cfg():
    return load_config(overrides=["matsuoka.cpg.warmup=1.0"])  # a shorter CPG warm-up: a cheaper run


@pytest.fixture(scope="module")
def logs(cfg, tmp_path_factory):
    """MCAP files as the pipeline writes them: Fig. 3's (several sinus runs, continuous
    simulator, events with a NaN racket velocity) and the Matsuoka loop's (CPG channel)."""
    folder = tmp_path_factory.mktemp("mcap")
    fig3 = experiments.simulate(
        cfg, model="sinus", engine="ode", bounces=3, starts=cfg["fig3"]["starts"], contact_end="separation", log=True
    ).trajectories
    _, matsuoka = experiments.matsuoka_runs(cfg, bounces=2, log=True)
    assert len(fig3) == 2 and len(matsuoka) == 2 and all("cpg" in tr for tr in matsuoka)
    assert any(math.isnan(e.get("v_r", 0.0)) for e in fig3[0]["events"])  # left out, never null
    paths = {"fig3": folder / "fig3.mcap", "matsuoka": folder / "matsuoka.mcap"}
    write_trajectories_mcap(paths["fig3"], fig3, cfg)
    write_trajectories_mcap(paths["matsuoka"], matsuoka, cfg)
    return paths, {"fig3": fig3, "matsuoka": matsuoka}


def _channels(path):
    """topic -> (schema, channel, [(log_time, data)]), every message of the file."""
    out = {}
    with path.open("rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            out.setdefault(channel.topic, (schema, channel, []))[2].append((message.log_time, message.data))
    return out


@pytest.mark.parametrize("name", ["fig3", "matsuoka"])
def test_every_channel_decodes_in_the_viewers(logs, name):
    paths, runs = logs
    channels = _channels(paths[name])
    kinds = {"ball", "racket", "events", "scene"} | ({"cpg"} if name == "matsuoka" else set())
    assert set(channels) == {f"/{tr['run_id']}/{kind}" for tr in runs[name] for kind in kinds}
    for topic, (schema, channel, messages) in channels.items():
        if channel.message_encoding == "json":
            assert schema.encoding == "jsonschema", topic
            check_json_channel(schema.data, [data for _, data in messages])
        else:
            assert (channel.message_encoding, schema.encoding) == ("protobuf", "protobuf"), topic
            assert schema.name == "foxglove.SceneUpdate", topic
            cls = protobuf_class(schema.name, schema.data)
            assert cls.DESCRIPTOR.file.pool is not descriptor_pool.Default()
            for _, data in messages:
                cls.FromString(data)


@pytest.mark.parametrize("name", ["fig3", "matsuoka"])
def test_the_scene_shows_the_ball_and_the_racket(logs, cfg, name):
    paths, runs = logs
    channels = _channels(paths[name])
    diameter = 2 * cfg["ball"]["radius"]
    for j, tr in enumerate(runs[name]):
        run = tr["run_id"]
        schema, _, scene = channels[f"/{run}/scene"]
        cls = protobuf_class(schema.name, schema.data)
        ball = {t: json.loads(d) for t, d in channels[f"/{run}/ball"][2]}
        racket = {t: json.loads(d) for t, d in channels[f"/{run}/racket"][2]}
        last = j == len(runs[name]) - 1
        drawn = scene if last else scene[:-1]
        assert [t for t, _ in drawn] == list(ball)  # one update per sample, at its log time
        for log_time, data in drawn:
            update = cls.FromString(data)
            entities = {e.id: e for e in update.entities}
            assert set(entities) == {"ball", "racket", "reference"} and not update.deletions
            for e in update.entities:
                assert e.frame_id == SCENE_FRAME
                assert e.timestamp.seconds * 10**9 + e.timestamp.nanos == log_time
            (sphere,) = entities["ball"].spheres
            assert sphere.pose.position.z == ball[log_time]["x"]
            assert (sphere.size.x, sphere.size.y, sphere.size.z) == (diameter,) * 3
            assert sphere.pose.orientation.w == 1.0 and sphere.color.a == 1.0
            (box,) = entities["racket"].cubes
            assert box.pose.position.z + box.size.z / 2 == pytest.approx(racket[log_time]["x"], abs=1e-15)
            (ghost,) = entities["reference"].cubes
            assert ghost.pose.position.z + ghost.size.z / 2 == pytest.approx(racket[log_time]["x_ref"], abs=1e-15)
        if not last:  # the run leaves the scene as the next one starts
            log_time, data = scene[-1]
            update = cls.FromString(data)
            assert not update.entities and [d.type for d in update.deletions] == [1]  # ALL
            next_run = runs[name][j + 1]["run_id"]
            assert log_time == read_mcap_summary(paths[name])["time_offsets"][next_run]  # its time base's 0
            assert log_time <= min(t for t, _ in channels[f"/{next_run}/ball"][2])


def test_runs_do_not_share_the_timeline(logs):
    paths, runs = logs
    for name, path in paths.items():
        channels = _channels(path)
        spans = []
        for tr in runs[name]:
            times = [t for kind in ("ball", "racket", "events") for t, _ in channels[f"/{tr['run_id']}/{kind}"][2]]
            spans.append((min(times), max(times)))
        assert spans[0][0] == round(runs[name][0]["t"][0] * 1e9)  # the first run keeps its own times
        assert all(a[1] < b[0] for a, b in itertools.pairwise(spans)), (name, spans)


# ---------------------------------------------------------------- the check can fail


_GOOD = {"type": "object", "properties": {"t": {"type": "number"}, "x": {"type": "number"}}, "required": ["t"]}


@pytest.mark.parametrize(
    ("field", "message"),
    [
        ({"type": ["number", "null"]}, "union type"),
        ({"type": "null"}, "unsupported type 'null'"),
        ({"description": "no type"}, "unsupported type None"),
        ({"type": "array", "items": {"type": ["number", "null"]}}, "unsupported item type"),
        ({"type": "object", "properties": {"z": {"type": ["integer", "null"]}}}, "x.z: union type"),
        ({"type": "string", "contentEncoding": "base32"}, "contentEncoding"),
    ],
    ids=["number-or-null", "null", "no-type", "array-of-union", "nested-union", "encoding"],
)
def test_schemas_the_viewers_reject_are_rejected(field, message):
    schema = {**_GOOD, "properties": {**_GOOD["properties"], "x": field}}
    with pytest.raises(ValueError, match=message):
        check_json_channel(json.dumps(schema).encode(), [b'{"t": 0.0}'])


@pytest.mark.parametrize(
    "payload",
    [b'{"t": 0.0, "x": null}', b'{"t": 0.0, "x": "1.5"}', b'{"x": 1.0}', b'{"t": 0.0, "y": 1.0}'],
    ids=["null-number", "string-number", "missing-required", "undeclared-field"],
)
def test_messages_the_viewers_cannot_use_are_rejected(payload):
    check_json_channel(json.dumps(_GOOD).encode(), [b'{"t": 0.0, "x": 1.5}', b'{"t": 1.0}'])  # fine
    with pytest.raises(jsonschema.ValidationError):
        check_json_channel(json.dumps(_GOOD).encode(), [payload])


def test_a_descriptor_set_without_its_imports_is_rejected(logs):
    paths, _ = logs
    schema, _, _ = next(v for k, v in _channels(paths["fig3"]).items() if k.endswith("/scene"))
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    assert [f.name for f in fds.file][-1] == "foxglove/SceneUpdate.proto"
    assert "google/protobuf/timestamp.proto" in [f.name for f in fds.file]
    del fds.file[0]
    with pytest.raises(TypeError):
        protobuf_class(schema.name, fds.SerializeToString())


def test_the_scene_encoder_gives_the_bytes_of_a_fresh_message(cfg):
    from bbstudy.io.mcap_log import _scene_update, _SceneEncoder

    encoder = _SceneEncoder(0.02)
    for ns, heights in [(0, (0.0, 0.0, 0.0)), (1_234_567_891, (0.5, -0.01, 0.02)), (7, (np.nan, 0.1, np.inf))]:
        fresh = _scene_update(ns, dict(zip(("ball", "racket", "reference"), heights, strict=True)), 0.02)
        assert encoder.encode(ns, *heights) == fresh.SerializeToString(deterministic=True)
