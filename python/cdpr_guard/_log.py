"""Read a cdpr-guard flight record (MCAP, JSON-encoded channels) into numpy arrays."""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable
from os import PathLike
from typing import Any

import numpy as np
import numpy.typing as npt

from cdpr_guard._native import LogError

__all__ = ["read_log"]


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


def read_log(
    path: str | PathLike[str], topics: Iterable[str] | None = None
) -> dict[str, dict[str, npt.NDArray[Any]]]:
    """Read an MCAP flight record into ``{topic: {field: array}}``.

    Each JSON message is flattened (nested objects become ``a.b`` keys); the values of one
    field across the messages of a channel are stacked into a numpy array (one row per
    message). Fields named ``*_bits`` (IEEE-754 bit patterns, e.g. on ``/input``) are decoded
    to float64 bit for bit and stored under the name without the suffix. Every channel also
    gets ``log_time_ns`` (uint64). Raises :class:`cdpr_guard.LogError` when the file cannot
    be read or a message is not JSON.
    """
    try:
        from mcap.reader import make_reader
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise LogError("read_log needs the `mcap` package: pip install 'cdpr-guard[log]'") from e
    wanted = None if topics is None else set(topics)
    rows: dict[str, list[dict[str, Any]]] = {}
    times: dict[str, list[int]] = {}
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
