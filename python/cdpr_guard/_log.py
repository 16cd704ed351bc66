"""Read a cdpr-guard flight record (MCAP, JSON-encoded channels) into numpy arrays.

The log's schema has one definition, in Rust (``cdpr_guard::log::CHANNELS``: topic names and
each message's fields); the recorder writes it into every file as the JSON schema of each
channel (``properties``, ``required``, ``x-cdpr-guard``). This reader takes the channels and
their required fields from the file it reads, so it needs no list of its own, and a message
that lacks a field its channel's schema requires is a :class:`cdpr_guard.LogError`.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable
from os import PathLike
from typing import Any

import numpy as np
import numpy.typing as npt

from cdpr_guard._native import LogError

__all__ = ["read_log", "read_schema"]


def _bits_to_f64(values: Any) -> npt.NDArray[np.float64]:
    raw = np.asarray(values, dtype=np.uint64)
    return raw.view(np.float64).copy()


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = value


def _column(name: str, values: list[Any]) -> npt.NDArray[Any]:
    if name.endswith("_bits"):
        try:
            return _bits_to_f64(values)
        except (TypeError, ValueError, OverflowError):
            pass
    try:
        arr = np.asarray(values)
    except ValueError:  # ragged lists
        return np.asarray(values, dtype=object)
    if arr.dtype.kind in "iub" or arr.dtype.kind == "f":
        return arr
    return np.asarray(values, dtype=object)


def _schema_of(schema: Any) -> dict[str, Any]:
    """The JSON schema of an MCAP schema record (``{}`` when not JSON schema or empty)."""
    if schema is None or getattr(schema, "encoding", "") != "jsonschema" or not schema.data:
        return {}
    try:
        doc = json.loads(schema.data)
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise LogError(f"schema {schema.name} is not JSON: {e}") from e
    return doc if isinstance(doc, dict) else {}


def _channel_schema(doc: dict[str, Any]) -> dict[str, Any]:
    ext = doc.get("x-cdpr-guard", {})
    return {
        "title": doc.get("title", ""),
        "properties": list(doc.get("properties", {})),
        "required": list(doc.get("required", [])),
        "per_cycle": ext.get("per_cycle") if isinstance(ext, dict) else None,
        "log_format": ext.get("log_format") if isinstance(ext, dict) else None,
    }


def read_schema(path: str | PathLike[str]) -> dict[str, dict[str, Any]]:
    """The schema a flight record declares: ``{topic: {"title", "properties", "required",
    "per_cycle", "log_format"}}`` from each channel's JSON schema record (the Rust table
    ``cdpr_guard::log::CHANNELS`` in files written by cdpr-guard). Raises
    :class:`cdpr_guard.LogError` when the file cannot be read."""
    try:
        from mcap.reader import make_reader
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise LogError("read_schema needs the `mcap` package: pip install 'cdpr-guard[log]'") from e
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except (OSError, struct.error, Exception) as e:  # mcap raises its own error types
        raise LogError(f"cannot read flight record {path}: {e}") from e
    if summary is None:
        raise LogError(f"{path}: no summary section (an unfinished file); read_log still reads it")
    out: dict[str, dict[str, Any]] = {}
    for ch in summary.channels.values():
        out[ch.topic] = _channel_schema(_schema_of(summary.schemas.get(ch.schema_id)))
    return out


def read_log(
    path: str | PathLike[str], topics: Iterable[str] | None = None
) -> dict[str, dict[str, npt.NDArray[Any]]]:
    """Read an MCAP flight record into ``{topic: {field: array}}``.

    Each JSON message is flattened (nested objects become ``a.b`` keys); the values of one
    field across the messages of a channel are stacked into a numpy array (one row per
    message). Fields named ``*_bits`` (IEEE-754 bit patterns, e.g. on ``/input``) are decoded
    to float64 bit for bit and stored under the name without the suffix. Every channel also
    gets ``log_time_ns`` (uint64). Raises :class:`cdpr_guard.LogError` when the file cannot
    be read, a message is not JSON, or a message lacks a field its channel's schema record
    requires (see :func:`read_schema`).
    """
    try:
        from mcap.reader import make_reader
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise LogError("read_log needs the `mcap` package: pip install 'cdpr-guard[log]'") from e
    wanted = None if topics is None else set(topics)
    rows: dict[str, list[dict[str, Any]]] = {}
    times: dict[str, list[int]] = {}
    required: dict[int, list[str]] = {}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            for _schema, channel, message in reader.iter_messages(topics=None if wanted is None else list(wanted)):
                if channel.message_encoding != "json":
                    continue
                try:
                    doc = json.loads(message.data)
                except (UnicodeDecodeError, json.JSONDecodeError) as e:
                    raise LogError(f"{path}: message on {channel.topic} is not JSON: {e}") from e
                req = required.get(channel.id)
                if req is None:
                    req = _channel_schema(_schema_of(_schema))["required"]
                    required[channel.id] = req
                missing = [k for k in req if not isinstance(doc, dict) or k not in doc]
                if missing:
                    raise LogError(
                        f"{path}: message on {channel.topic} lacks field(s) {missing} its schema "
                        f"{getattr(_schema, 'name', '?')} requires"
                    )
                flat: dict[str, Any] = {}
                _flatten("", doc, flat)
                rows.setdefault(channel.topic, []).append(flat)
                times.setdefault(channel.topic, []).append(message.log_time)
    except LogError:
        raise
    except (OSError, struct.error, Exception) as e:  # mcap raises its own error types
        raise LogError(f"cannot read flight record {path}: {e}") from e
    result: dict[str, dict[str, npt.NDArray[Any]]] = {}
    for topic, msgs in rows.items():
        keys: list[str] = []
        for m in msgs:
            for k in m:
                if k not in keys:
                    keys.append(k)
        cols: dict[str, npt.NDArray[Any]] = {"log_time_ns": np.asarray(times[topic], dtype=np.uint64)}
        for k in keys:
            values = [m.get(k) for m in msgs]
            if any(v is None for v in values):
                cols[k] = np.asarray(values, dtype=object)
                continue
            name = k[: -len("_bits")] if k.endswith("_bits") else k
            cols[name] = _column(k, values)
        result[topic] = cols
    return result
