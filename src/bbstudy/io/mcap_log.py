"""MCAP logs of simulation trajectories, readable in Foxglove and Lichtblick.

One file holds any number of runs. Each run ``<run_id>`` has the channels

``/<run_id>/ball``, ``/<run_id>/racket``, ``/<run_id>/events``, ``/<run_id>/cpg``
    JSON messages with a JSON Schema each (``bbstudy.Ball``, ``.Racket``, ``.Event``,
    ``.Cpg``; the CPG channel only for a run that has one): ``timestamp`` (the log time),
    ``t`` (the simulation time [s]) and the run's values in SI units.
``/<run_id>/scene``
    ``foxglove.SceneUpdate`` (protobuf, the well-known schema of Foxglove's 3D panel,
    from the ``foxglove-schemas-protobuf`` package): at each sample a sphere for the
    ball at its height and thin boxes for the racket and its reference motion, in frame
    ``world`` (z up, metres).

The schemas are those the viewers' JSON Schema parser accepts: every field has one plain
``type`` (no ``["number", "null"]`` unions, no ``null``). A non-finite value (JSON has no
NaN) is left out of its message, and only ``timestamp``, ``t`` and the fields that are
always finite are ``required``; the 3D scene then deletes the entity instead.

Time base: each run has its own. Runs follow one another on the log timeline, in input
order: a run's log time is its simulation time plus an offset, a whole number of
seconds at least one second after the end of the run before it (the first run's offset is
0). So a viewer's single timeline plays the runs one after another instead of on top of
each other, and every run's messages keep their simulation time in ``t``. The offset of a
run is in its channels' metadata (``log_time_offset_ns``) and in
:func:`read_mcap_summary`'s ``time_offsets``. At the next run's start the scene of the run
before is deleted, so a 3D panel showing every ``/*/scene`` shows one run at a time.

Messages are written in nondecreasing log time over the whole file (ties keep the order
run, channel, sample), the provenance is a metadata record named
:data:`PROVENANCE_RECORD`, and the same input gives the same bytes. Design notes:
``docs/design.md``, section ``bbstudy.io.mcap_log``.
"""

from __future__ import annotations

import functools
import heapq
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory
from mcap.reader import make_reader
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from bbstudy import __version__
from bbstudy.io.atomic import atomic_output
from bbstudy.io.provenance import decode_provenance, provenance_metadata

__all__ = [
    "EVENT_KINDS",
    "PROVENANCE_RECORD",
    "RUN_GAP_NS",
    "SCENE_FRAME",
    "McapMessage",
    "read_mcap_messages",
    "read_mcap_summary",
    "write_trajectories_mcap",
]

#: Name of the metadata record that holds the provenance.
PROVENANCE_RECORD = "bbstudy.io.provenance"
#: Kinds of event a trajectory may log.
EVENT_KINDS = ("contact_start", "contact_end", "apex", "failure")
#: Least log-time gap between the end of a run and the start of the next [ns].
RUN_GAP_NS = 1_000_000_000
#: Frame of the 3D scene (z up, metres).
SCENE_FRAME = "world"

_CHUNK_SIZE = 1 << 20  # fixed, so chunk boundaries (and bytes) depend on the data only
_LIBRARY = f"bbstudy/{__version__}; {LIBRARY_IDENTIFIER}"
_SAMPLED = ("x_b", "v_b", "x_r", "v_r", "x_u", "v_u", "in_contact")
_NUMBER = {"type": "number"}  # one plain type: the viewers reject unions and null
_SECOND = 1_000_000_000
# 3D scene: racket and reference as boxes whose top face is at the position [m]
_RACKET_SIZE = (0.25, 0.25, 0.01)
_COLORS = {
    "ball": (1.0, 0.55, 0.0, 1.0),
    "racket": (0.2, 0.4, 0.8, 1.0),
    "reference": (0.5, 0.5, 0.5, 0.3),
}


class McapMessage(NamedTuple):
    """One decoded message, as :func:`read_mcap_messages` returns it."""

    topic: str
    log_time: int
    publish_time: int
    sequence: int
    data: dict


def _timestamp_schema() -> dict:
    return {
        "type": "object",
        "title": "time",
        "description": "log time of the message (the run's time base: simulation time plus the run's offset)",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
        },
        "required": ["sec", "nsec"],
    }


def _object_schema(title: str, description: str, fields: dict[str, dict], required: Sequence[str] = ()) -> dict:
    props = {
        "timestamp": _timestamp_schema(),
        "t": {**_NUMBER, "description": "simulation time [s]"},
        **fields,
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        # The sampled values are left out when they are not finite, so only these are required.
        "required": ["timestamp", "t", *required],
    }


def _ball_schema() -> dict:
    return _object_schema(
        "bbstudy.Ball",
        "ball centre state",
        {
            "x": {**_NUMBER, "description": "ball centre height x_b [m]"},
            "v": {**_NUMBER, "description": "ball velocity v_b [m/s]"},
        },
    )


def _racket_schema() -> dict:
    return _object_schema(
        "bbstudy.Racket",
        "racket state and its reference motion",
        {
            "x": {**_NUMBER, "description": "racket position x_r [m]"},
            "v": {**_NUMBER, "description": "racket velocity v_r [m/s]"},
            "x_ref": {**_NUMBER, "description": "reference position x_u [m]"},
            "v_ref": {**_NUMBER, "description": "reference velocity v_u [m/s]"},
            "in_contact": {"type": "boolean", "description": "ball on the racket"},
        },
        required=["in_contact"],
    )


def _event_schema(extra_fields: dict[str, str]) -> dict:
    fields: dict[str, dict] = {
        "kind": {"type": "string", "enum": list(EVENT_KINDS)},
        "bounce": {"type": "integer", "description": "bounce index"},
    }
    # The extra fields are optional: not every kind of event has every field.
    fields.update({name: {"type": kind} for name, kind in extra_fields.items()})
    return _object_schema("bbstudy.Event", "discrete event of the bouncing cycle", fields, required=["kind", "bounce"])


def _cpg_schema(names: Sequence[str]) -> dict:
    return _object_schema(
        "bbstudy.Cpg",
        "central pattern generator signals",
        {name: {**_NUMBER, "description": f"CPG signal {name}"} for name in names},
    )


def _json_bytes(obj: Any) -> bytes:
    # Sorted keys and repr floats: the same values always encode to the same bytes.
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False).encode("utf-8")


def _num(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _finite(**values: Any) -> dict[str, float]:
    """The finite ones of ``values`` as floats: a non-finite value is left out of its message."""
    out = {}
    for key, value in values.items():
        v = _num(value)
        if v is not None:
            out[key] = v
    return out


def _time_ns(t: float, where: str) -> int:
    t = float(t)
    if not math.isfinite(t) or t < 0:
        raise ValueError(f"{where}: time {t!r} must be finite and >= 0 (MCAP log times are unsigned)")
    return round(t * 1e9)


def _stamp(ns: int) -> dict:
    return {"sec": ns // _SECOND, "nsec": ns % _SECOND}


def _event_field_kind(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "boolean"
    if isinstance(value, (int, np.integer)):
        return "integer"
    if isinstance(value, (float, np.floating)):
        return "number"
    if isinstance(value, str):
        return "string"
    raise TypeError(f"event field value {value!r} must be a float, int, bool or str")


def _event_value(value: Any) -> Any:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _num(value)  # None: left out
    return value


def _check_run(traj: Mapping[str, Any], seen: set[str]) -> tuple[str, np.ndarray]:
    run_id = traj.get("run_id")
    if not isinstance(run_id, str) or not run_id or run_id != run_id.strip("/") or any(c.isspace() for c in run_id):
        raise ValueError(f"run_id {run_id!r} must be a non-empty string without spaces or leading/trailing '/'")
    if run_id in seen:
        raise ValueError(f"run_id {run_id!r} appears twice")
    seen.add(run_id)
    t = np.asarray(traj["t"], dtype=float)
    if t.ndim != 1:
        raise ValueError(f"run {run_id!r}: t must be one-dimensional, got shape {t.shape}")
    for name in _SAMPLED:
        if np.shape(traj[name]) != t.shape:
            raise ValueError(f"run {run_id!r}: {name} has shape {np.shape(traj[name])}, t has {t.shape}")
    for name, values in (traj.get("cpg") or {}).items():
        if np.shape(values) != t.shape:
            raise ValueError(f"run {run_id!r}: cpg[{name!r}] has shape {np.shape(values)}, t has {t.shape}")
    return run_id, t


def _ball_radius(cfg: Mapping) -> float:
    try:
        radius = float(cfg["ball"]["radius"])
    except (KeyError, TypeError, ValueError):
        raise ValueError("cfg: ball.radius [m] is needed to draw the ball in the 3D scene") from None
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"cfg: ball.radius = {radius!r} must be finite and > 0")
    return radius


def _stream(times_ns: list[int], payloads: Iterator[bytes] | list[bytes]) -> list[tuple[int, bytes]]:
    # Stable sort by time: equal times keep their input order.
    order = sorted(range(len(times_ns)), key=times_ns.__getitem__)
    payloads = list(payloads)
    return [(times_ns[i], payloads[i]) for i in order]


def _set_time(stamp: Any, ns: int) -> None:
    stamp.seconds, stamp.nanos = divmod(ns, _SECOND)


def _scene_update(ns: int, heights: Mapping[str, float], radius: float) -> SceneUpdate:
    """One ``foxglove.SceneUpdate``: the ball, the racket and the reference at their heights.

    An entity whose height is not finite is deleted instead of drawn.
    """
    update = SceneUpdate()
    for name, z in heights.items():
        if not math.isfinite(z):
            deletion = update.deletions.add()
            _set_time(deletion.timestamp, ns)
            deletion.type = SceneEntityDeletion.MATCHING_ID
            deletion.id = name
            continue
        entity = update.entities.add()
        _set_time(entity.timestamp, ns)
        entity.frame_id = SCENE_FRAME
        entity.id = name
        shape: SpherePrimitive | CubePrimitive  # the same pose, size and color fields
        if name == "ball":
            shape, size, centre = entity.spheres.add(), (2 * radius,) * 3, z
        else:  # a box whose top face is at the racket (reference) position
            shape, size, centre = entity.cubes.add(), _RACKET_SIZE, z - _RACKET_SIZE[2] / 2
        shape.pose.position.z = centre
        shape.pose.orientation.w = 1.0
        shape.size.x, shape.size.y, shape.size.z = size
        shape.color.r, shape.color.g, shape.color.b, shape.color.a = _COLORS[name]
    return update


class _SceneEncoder:
    """Encodes the scene of one run; the same bytes as :func:`_scene_update`, faster.

    Every sample with finite heights only changes the times and heights of one template
    message (a fresh message per sample costs six times as much).
    """

    def __init__(self, radius: float) -> None:
        self.radius = radius
        self.template = _scene_update(0, dict.fromkeys(_COLORS, 0.0), radius)
        self.stamps = [entity.timestamp for entity in self.template.entities]
        ball, racket, reference = self.template.entities
        self.positions = [
            ball.spheres[0].pose.position,
            racket.cubes[0].pose.position,
            reference.cubes[0].pose.position,
        ]
        self.shifts = [0.0, _RACKET_SIZE[2] / 2, _RACKET_SIZE[2] / 2]

    def encode(self, ns: int, ball: float, racket: float, reference: float) -> bytes:
        heights = (ball, racket, reference)
        if not all(math.isfinite(z) for z in heights):
            update = _scene_update(ns, dict(zip(_COLORS, heights, strict=True)), self.radius)
            return update.SerializeToString(deterministic=True)
        for stamp in self.stamps:
            _set_time(stamp, ns)
        for position, z, shift in zip(self.positions, heights, self.shifts, strict=True):
            position.z = z - shift
        return self.template.SerializeToString(deterministic=True)


def _scene_clear(ns: int) -> bytes:
    """A ``foxglove.SceneUpdate`` that deletes every entity of its topic."""
    update = SceneUpdate()
    deletion = update.deletions.add()
    _set_time(deletion.timestamp, ns)
    deletion.type = SceneEntityDeletion.ALL
    return update.SerializeToString(deterministic=True)


@functools.cache
def _scene_schema() -> tuple[str, str, bytes]:
    """``(name, encoding, data)``: ``foxglove.SceneUpdate`` with its FileDescriptorSet.

    The set holds the message's file and everything it imports, each after its imports
    (the order protobuf's descriptor pools need), serialised deterministically.
    """
    fds = descriptor_pb2.FileDescriptorSet()
    done: set[str] = set()

    def add(file: Any) -> None:
        if file.name in done:
            return
        done.add(file.name)
        for dependency in file.dependencies:
            add(dependency)
        file.CopyToProto(fds.file.add())

    add(SceneUpdate.DESCRIPTOR.file)
    return SceneUpdate.DESCRIPTOR.full_name, "protobuf", fds.SerializeToString(deterministic=True)


def _sampled_messages(
    run_id: str, t: np.ndarray, traj: Mapping[str, Any], offset: int, radius: float
) -> tuple[list, list, list | None, list]:
    ns = [offset + _time_ns(ti, f"run {run_id!r}") for ti in t]
    cols = {name: np.asarray(traj[name]) for name in _SAMPLED}
    ball, racket, scene = [], [], []
    encoder = _SceneEncoder(radius)
    for i, n in enumerate(ns):
        base = {"timestamp": _stamp(n), "t": float(t[i])}
        ball.append(_json_bytes({**base, **_finite(x=cols["x_b"][i], v=cols["v_b"][i])}))
        racket.append(
            _json_bytes(
                {
                    **base,
                    **_finite(x=cols["x_r"][i], v=cols["v_r"][i], x_ref=cols["x_u"][i], v_ref=cols["v_u"][i]),
                    "in_contact": bool(cols["in_contact"][i]),
                }
            )
        )
        scene.append(encoder.encode(n, float(cols["x_b"][i]), float(cols["x_r"][i]), float(cols["x_u"][i])))
    cpg = None
    signals = traj.get("cpg")
    if signals:
        names = sorted(signals)
        arrays = {k: np.asarray(signals[k], dtype=float) for k in names}
        cpg = [
            _json_bytes({"timestamp": _stamp(n), "t": float(t[i]), **_finite(**{k: arrays[k][i] for k in names})})
            for i, n in enumerate(ns)
        ]
    return _stream(ns, ball), _stream(ns, racket), (None if cpg is None else _stream(ns, cpg)), _stream(ns, scene)


def _event_messages(run_id: str, events: Sequence[Mapping[str, Any]], offset: int) -> tuple[list, dict[str, str]]:
    fields: dict[str, str] = {}
    ns, payloads = [], []
    for j, event in enumerate(events):
        where = f"run {run_id!r} event {j}"
        kind = event.get("kind")
        if kind not in EVENT_KINDS:
            raise ValueError(f"{where}: kind {kind!r} is not one of {EVENT_KINDS}")
        bounce = event.get("bounce")
        if isinstance(bounce, bool) or not isinstance(bounce, (int, np.integer)):
            raise ValueError(f"{where}: bounce {bounce!r} must be an integer")  # noqa: TRY004  # every malformed event is a ValueError
        n = offset + _time_ns(event["t"], where)
        msg: dict[str, Any] = {"timestamp": _stamp(n), "t": float(event["t"]), "kind": kind, "bounce": int(bounce)}
        for name in sorted(k for k in event if k not in ("t", "kind", "bounce")):
            if name == "timestamp":
                raise ValueError(f"{where}: field name 'timestamp' is reserved")
            kind_of = _event_field_kind(event[name])
            previous = fields.setdefault(name, kind_of)
            if previous != kind_of:
                # 1 and 1.5 in one field: call it a number; anything else is a mix-up.
                if {previous, kind_of} == {"integer", "number"}:
                    fields[name] = "number"
                else:
                    raise ValueError(f"{where}: field {name!r} is {kind_of}, earlier events have {previous}")
            value = _event_value(event[name])
            if value is not None:
                msg[name] = value
        ns.append(n)
        payloads.append(_json_bytes(msg))
    return _stream(ns, payloads), dict(sorted(fields.items()))


def _run_end_ns(t: np.ndarray, events: Sequence[Mapping[str, Any]], run_id: str) -> int:
    """The run's last sample or event time [ns], on its own time base (0 for an empty run)."""
    ends = [_time_ns(t.max(), f"run {run_id!r}")] if t.size else []
    ends += [_time_ns(e["t"], f"run {run_id!r} event {j}") for j, e in enumerate(events)]
    return max(ends, default=0)


def write_trajectories_mcap(
    path: str | os.PathLike,
    trajectories: Sequence[Mapping[str, Any]],
    cfg: Mapping,
    seed: int | None = None,
    extra: Mapping[str, Any] | None = None,
) -> None:
    """Write simulation trajectories to an MCAP file.

    Parameters
    ----------
    path : path-like
        Target ``.mcap`` file; written atomically.
    trajectories : sequence of mapping
        One per run: ``run_id`` (str, unique), ``t`` (n,) [s] (>= 0), ``x_b``, ``v_b``,
        ``x_r``, ``v_r``, ``x_u``, ``v_u`` (n,), ``in_contact`` (n,) bool, ``events``
        (list of mappings with ``t``, ``kind`` in :data:`EVENT_KINDS`, ``bounce`` (int)
        and other float/int/bool/str fields) and optionally ``cpg`` (mapping of name to
        (n,) array).
    cfg : mapping
        Resolved configuration (provenance; ``ball.radius`` sizes the ball of the scene).
    seed : int, optional
        Seed of the stage (provenance).
    extra : mapping, optional
        More provenance entries.

    Raises
    ------
    ValueError
        Malformed trajectories (shapes, negative or non-finite times, unknown event
        kinds, duplicate run ids) or no ``ball.radius`` in ``cfg``. Nothing is written then.

    Notes
    -----
    The channels, schemas and time base are in the module's docstring: each run's log
    time is its simulation time plus its offset (0 for the first run, then whole
    seconds, at least :data:`RUN_GAP_NS` after the run before ends); non-finite samples
    are left out of their messages. Messages of all channels are merged into one
    nondecreasing log-time order; ties keep the order run, channel (ball, racket,
    events, cpg, scene), sample.
    """
    radius = _ball_radius(cfg)
    schemas, channels, streams = _encoded_runs(trajectories, radius)  # checked before the file is opened
    _write_streams(path, provenance_metadata(cfg, seed, extra), schemas, channels, streams)


def _encoded_runs(trajectories, radius):
    """Every run's channels encoded and checked: the schemas in first-use order, the
    channels ``(topic, schema index, encoding, metadata)`` and each channel's messages
    ``(log time [ns], data)``."""
    schemas: list[tuple[str, str, bytes]] = []  # (name, encoding, data), registered in first-use order
    channels: list[tuple[str, int, str, dict[str, str]]] = []  # (topic, schema index, encoding, metadata)
    streams: list[list[tuple[int, bytes]]] = []
    seen: set[str] = set()

    def schema_index(entry: tuple[str, str, bytes]) -> int:
        if entry not in schemas:
            schemas.append(entry)
        return schemas.index(entry)

    def add(topic: str, schema: dict | tuple[str, str, bytes], stream: list, metadata: dict[str, str]) -> None:
        if isinstance(schema, dict):
            index, encoding = schema_index((schema["title"], "jsonschema", _json_bytes(schema))), "json"
        else:
            index, encoding = schema_index(schema), "protobuf"
        channels.append((topic, index, encoding, metadata))
        streams.append(stream)

    offset = 0
    previous_scene: list | None = None
    for traj in trajectories:
        run_id, t = _check_run(traj, seen)
        events_in = traj.get("events") or []
        if previous_scene is not None:  # the run before leaves the 3D scene as this one starts
            previous_scene.append((offset, _scene_clear(offset)))
        ball, racket, cpg, scene = _sampled_messages(run_id, t, traj, offset, radius)
        events, event_fields = _event_messages(run_id, events_in, offset)
        metadata = {"run_id": run_id, "log_time_offset_ns": str(offset)}
        add(f"/{run_id}/ball", _ball_schema(), ball, metadata)
        add(f"/{run_id}/racket", _racket_schema(), racket, metadata)
        add(f"/{run_id}/events", _event_schema(event_fields), events, metadata)
        if cpg is not None:
            add(f"/{run_id}/cpg", _cpg_schema(sorted(traj["cpg"])), cpg, metadata)
        add(f"/{run_id}/scene", _scene_schema(), scene, metadata)
        previous_scene = scene
        end = offset + _run_end_ns(t, events_in, run_id)
        offset = -(-(end + RUN_GAP_NS) // _SECOND) * _SECOND  # whole seconds, at least the gap after the end
    return schemas, channels, streams


def _write_streams(path, provenance, schemas, channels, streams) -> None:
    """The MCAP file, atomically: provenance, schemas, channels, and every message in one
    nondecreasing log-time order (ties: the earlier stream first)."""
    with atomic_output(path) as tmp, tmp.open("wb") as fh:
        writer = Writer(fh, chunk_size=_CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start(profile="", library=_LIBRARY)
        writer.add_metadata(PROVENANCE_RECORD, provenance)
        schema_ids = [writer.register_schema(name=n, encoding=e, data=d) for n, e, d in schemas]
        channel_ids = [
            writer.register_channel(topic=topic, message_encoding=enc, schema_id=schema_ids[s], metadata=md)
            for topic, s, enc, md in channels
        ]
        sequence = [0] * len(channel_ids)
        # heapq.merge is stable: on equal keys the earlier stream comes first.
        tagged = ([(ns, c, data) for ns, data in stream] for c, stream in enumerate(streams))
        for ns, c, data in heapq.merge(*tagged, key=lambda item: item[0]):
            writer.add_message(channel_id=channel_ids[c], log_time=ns, data=data, publish_time=ns, sequence=sequence[c])
            sequence[c] += 1
        writer.finish()


def read_mcap_summary(path: str | os.PathLike) -> dict[str, Any]:
    """Summarise an MCAP file.

    Parameters
    ----------
    path : path-like
        ``.mcap`` file.

    Returns
    -------
    summary : dict
        ``message_counts`` (topic -> count, every channel, sorted by topic),
        ``message_count``, ``start_time_ns``, ``end_time_ns``, ``library``,
        ``metadata`` (record name -> string map), ``time_offsets`` (run id -> the
        log-time offset of its time base [ns], from the channels' metadata; empty for a
        file without it) and ``provenance`` (the ``bbstudy.io.provenance`` record
        decoded by :func:`bbstudy.io.provenance.decode_provenance`, empty if absent).
    """
    with Path(path).open("rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        counts: dict[str, int] = {}
        channels: dict[int, Any] = {}
        start: int | None  # [ns] None in a file without messages
        end: int | None
        if summary is not None and summary.statistics is not None:
            stats = summary.statistics
            channels = dict(summary.channels)
            for cid, channel in channels.items():
                counts[channel.topic] = counts.get(channel.topic, 0) + stats.channel_message_counts.get(cid, 0)
            start, end, total = stats.message_start_time, stats.message_end_time, stats.message_count
        else:  # no summary section: count by reading every message
            start = end = None
            for _, channel, message in reader.iter_messages(log_time_order=False):
                channels[channel.id] = channel
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                start = message.log_time if start is None else min(start, message.log_time)
                end = message.log_time if end is None else max(end, message.log_time)
            total = sum(counts.values())
    offsets = {
        c.metadata["run_id"]: int(c.metadata["log_time_offset_ns"])
        for c in channels.values()
        if "run_id" in c.metadata and "log_time_offset_ns" in c.metadata
    }
    return {
        "message_counts": dict(sorted(counts.items())),
        "message_count": total,
        "start_time_ns": start,
        "end_time_ns": end,
        "library": header.library,
        "metadata": metadata,
        "time_offsets": dict(sorted(offsets.items(), key=lambda item: (item[1], item[0]))),
        "provenance": decode_provenance(metadata.get(PROVENANCE_RECORD, {})),
    }


@functools.lru_cache(maxsize=16)
def _protobuf_class(name: str, data: bytes) -> Any:
    """The message class of a protobuf schema, built from its FileDescriptorSet alone."""
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(data).file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def _decode(schema: Any, channel: Any, data: bytes) -> dict:
    if channel.message_encoding == "json":
        return json.loads(data)
    if channel.message_encoding == "protobuf" and schema is not None and schema.encoding == "protobuf":
        message = _protobuf_class(schema.name, schema.data).FromString(data)
        return json_format.MessageToDict(message, preserving_proto_field_name=True)
    raise ValueError(f"{channel.topic}: cannot decode message encoding {channel.message_encoding!r}")


def read_mcap_messages(
    path: str | os.PathLike, topic: str | None = None, log_time_order: bool = False
) -> list[McapMessage]:
    """Read and decode the messages of an MCAP file.

    Parameters
    ----------
    path : path-like
        ``.mcap`` file.
    topic : str, optional
        Only this topic; default every topic.
    log_time_order : bool
        ``False`` (default): in the order they are stored in the file, which is how
        a test can check that the writer stored them in time order;
        ``True``: sorted by log time by the reader.

    Returns
    -------
    messages : list of McapMessage
        ``(topic, log_time, publish_time, sequence, data)``: ``data`` JSON-decoded, or for
        a protobuf channel decoded with the schema's FileDescriptorSet and converted to a
        dict (:func:`google.protobuf.json_format.MessageToDict`, proto field names).
    """
    with Path(path).open("rb") as fh:
        reader = make_reader(fh)
        topics = None if topic is None else [topic]
        return [
            McapMessage(
                channel.topic,
                message.log_time,
                message.publish_time,
                message.sequence,
                _decode(schema, channel, message.data),
            )
            for schema, channel, message in reader.iter_messages(topics=topics, log_time_order=log_time_order)
        ]
