"""MCAP logs of simulation trajectories, readable in Foxglove.

Design notes: ``docs/design.md``, section ``bbstudy.io.mcap_log``.
"""

from __future__ import annotations

import heapq
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from mcap.reader import make_reader
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from bbstudy import __version__
from bbstudy.io.atomic import atomic_output
from bbstudy.io.provenance import decode_provenance, provenance_metadata

__all__ = [
    "EVENT_KINDS",
    "PROVENANCE_RECORD",
    "McapMessage",
    "read_mcap_messages",
    "read_mcap_summary",
    "write_trajectories_mcap",
]

#: Name of the metadata record that holds the provenance.
PROVENANCE_RECORD = "bbstudy.io.provenance"
#: Kinds of event a trajectory may log.
EVENT_KINDS = ("contact_start", "contact_end", "apex", "failure")

_CHUNK_SIZE = 1 << 20  # fixed, so chunk boundaries (and bytes) depend on the data only
_LIBRARY = f"bbstudy/{__version__}; {LIBRARY_IDENTIFIER}"
_SAMPLED = ("x_b", "v_b", "x_r", "v_r", "x_u", "v_u", "in_contact")
_NUMBER = {"type": ["number", "null"]}  # null: a non-finite value (JSON has no NaN)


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
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
        },
        "required": ["sec", "nsec"],
    }


def _object_schema(title: str, description: str, fields: dict[str, dict]) -> dict:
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
        "required": list(props),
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
    )


def _event_schema(extra_fields: dict[str, str]) -> dict:
    fields: dict[str, dict] = {
        "kind": {"type": "string", "enum": list(EVENT_KINDS)},
        "bounce": {"type": "integer", "description": "bounce index"},
    }
    for name, kind in extra_fields.items():
        fields[name] = {"type": ["string", "null"]} if kind == "string" else {"type": [kind, "null"]}
    schema = _object_schema("bbstudy.Event", "discrete event of the bouncing cycle", fields)
    # The extra fields are optional: not every kind of event has every field.
    schema["required"] = ["timestamp", "t", "kind", "bounce"]
    return schema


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


def _time_ns(t: float, where: str) -> int:
    t = float(t)
    if not math.isfinite(t) or t < 0:
        raise ValueError(f"{where}: time {t!r} must be finite and >= 0 (MCAP log times are unsigned)")
    return round(t * 1e9)


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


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
        return _num(value)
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


def _stream(times_ns: list[int], payloads: Iterator[bytes] | list[bytes]) -> list[tuple[int, bytes]]:
    # Stable sort by time: equal times keep their input order.
    order = sorted(range(len(times_ns)), key=times_ns.__getitem__)
    payloads = list(payloads)
    return [(times_ns[i], payloads[i]) for i in order]


def _sampled_messages(run_id: str, t: np.ndarray, traj: Mapping[str, Any]) -> tuple[list, list, list | None]:
    ns = [_time_ns(ti, f"run {run_id!r}") for ti in t]
    cols = {name: np.asarray(traj[name]) for name in _SAMPLED}
    ball, racket = [], []
    for i, n in enumerate(ns):
        base = {"timestamp": _stamp(n), "t": _num(t[i])}
        ball.append(_json_bytes({**base, "x": _num(cols["x_b"][i]), "v": _num(cols["v_b"][i])}))
        racket.append(
            _json_bytes(
                {
                    **base,
                    "x": _num(cols["x_r"][i]),
                    "v": _num(cols["v_r"][i]),
                    "x_ref": _num(cols["x_u"][i]),
                    "v_ref": _num(cols["v_u"][i]),
                    "in_contact": bool(cols["in_contact"][i]),
                }
            )
        )
    cpg = None
    signals = traj.get("cpg")
    if signals:
        names = sorted(signals)
        arrays = {k: np.asarray(signals[k], dtype=float) for k in names}
        cpg = [
            _json_bytes({"timestamp": _stamp(n), "t": _num(t[i]), **{k: _num(arrays[k][i]) for k in names}})
            for i, n in enumerate(ns)
        ]
    return _stream(ns, ball), _stream(ns, racket), (None if cpg is None else _stream(ns, cpg))


def _event_messages(run_id: str, events: Sequence[Mapping[str, Any]]) -> tuple[list, dict[str, str]]:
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
        n = _time_ns(event["t"], where)
        msg: dict[str, Any] = {"timestamp": _stamp(n), "t": _num(event["t"]), "kind": kind, "bounce": int(bounce)}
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
            msg[name] = _event_value(event[name])
        ns.append(n)
        payloads.append(_json_bytes(msg))
    return _stream(ns, payloads), dict(sorted(fields.items()))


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
        Resolved configuration (provenance).
    seed : int, optional
        Seed of the stage (provenance).
    extra : mapping, optional
        More provenance entries.

    Raises
    ------
    ValueError
        Malformed trajectories (shapes, negative or non-finite times, unknown event
        kinds, duplicate run ids). Nothing is written then.

    Notes
    -----
    Non-finite samples are written as JSON ``null``. Messages of all channels are
    merged into one nondecreasing log-time order; ties keep the order run, channel
    (ball, racket, events, cpg), sample.
    """
    schemas: list[tuple[str, bytes]] = []  # (name, data), registered in first-use order
    channels: list[tuple[str, int]] = []  # (topic, index into schemas)
    streams: list[list[tuple[int, bytes]]] = []
    seen: set[str] = set()

    def schema_index(schema: dict) -> int:
        entry = (schema["title"], _json_bytes(schema))
        if entry not in schemas:
            schemas.append(entry)
        return schemas.index(entry)

    # Everything is encoded and checked before the file is opened.
    for traj in trajectories:
        run_id, t = _check_run(traj, seen)
        ball, racket, cpg = _sampled_messages(run_id, t, traj)
        events, event_fields = _event_messages(run_id, traj.get("events") or [])
        channels.append((f"/{run_id}/ball", schema_index(_ball_schema())))
        streams.append(ball)
        channels.append((f"/{run_id}/racket", schema_index(_racket_schema())))
        streams.append(racket)
        channels.append((f"/{run_id}/events", schema_index(_event_schema(event_fields))))
        streams.append(events)
        if cpg is not None:
            channels.append((f"/{run_id}/cpg", schema_index(_cpg_schema(sorted(traj["cpg"])))))
            streams.append(cpg)
    provenance = provenance_metadata(cfg, seed, extra)

    with atomic_output(path) as tmp, tmp.open("wb") as fh:
        writer = Writer(fh, chunk_size=_CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start(profile="", library=_LIBRARY)
        writer.add_metadata(PROVENANCE_RECORD, provenance)
        schema_ids = [writer.register_schema(name=n, encoding="jsonschema", data=d) for n, d in schemas]
        channel_ids = [
            writer.register_channel(topic=topic, message_encoding="json", schema_id=schema_ids[s], metadata={})
            for topic, s in channels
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
        ``metadata`` (record name -> string map) and ``provenance`` (the
        ``bbstudy.io.provenance`` record decoded by
        :func:`bbstudy.io.provenance.decode_provenance`, empty if absent).
    """
    with Path(path).open("rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        counts: dict[str, int] = {}
        if summary is not None and summary.statistics is not None:
            stats = summary.statistics
            for cid, channel in summary.channels.items():
                counts[channel.topic] = counts.get(channel.topic, 0) + stats.channel_message_counts.get(cid, 0)
            start, end, total = stats.message_start_time, stats.message_end_time, stats.message_count
        else:  # no summary section: count by reading every message
            start = end = None
            for _, channel, message in reader.iter_messages(log_time_order=False):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                start = message.log_time if start is None else min(start, message.log_time)
                end = message.log_time if end is None else max(end, message.log_time)
            total = sum(counts.values())
    return {
        "message_counts": dict(sorted(counts.items())),
        "message_count": total,
        "start_time_ns": start,
        "end_time_ns": end,
        "library": header.library,
        "metadata": metadata,
        "provenance": decode_provenance(metadata.get(PROVENANCE_RECORD, {})),
    }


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
        ``(topic, log_time, publish_time, sequence, data)``, ``data`` JSON-decoded.
    """
    with Path(path).open("rb") as fh:
        reader = make_reader(fh)
        topics = None if topic is None else [topic]
        return [
            McapMessage(
                channel.topic, message.log_time, message.publish_time, message.sequence, json.loads(message.data)
            )
            for _, channel, message in reader.iter_messages(topics=topics, log_time_order=log_time_order)
        ]
