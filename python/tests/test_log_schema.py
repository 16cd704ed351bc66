"""read_log / read_schema follow the flight log's one schema definition (Rust
``cdpr_guard::log::CHANNELS``, committed as docs/flight-log-schema.json and checked against the
Rust table by ``cargo test -p cdpr-guard --lib log::``): a log written the way the recorder
writes it (every channel, its JSON schema record, one message with every field) reads back with
every channel and field, and a message missing a required field is a LogError."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import REPO
from mcap.writer import Writer

import cdpr_guard as cg
from cdpr_guard._log import read_schema

LISTING = REPO / "docs" / "flight-log-schema.json"


def listing() -> dict[str, Any]:
    if not LISTING.exists():
        pytest.skip("the schema listing needs the repository checkout")
    return json.loads(LISTING.read_text())  # type: ignore[no-any-return]


def value(field: str) -> Any:
    """A JSON value of the kind the recorder writes for `field` (any value reads back)."""
    if field.endswith("_bits"):
        return [int(np.float64(0.25).view(np.uint64))] * 3
    if field.endswith(("_m", "_m_s", "_n", "_nm")) or field in ("votes", "branch", "hold_margin"):
        return [1.0, 2.0, 3.0]
    return 7


def write_log(path: Path, doc: dict[str, Any], drop: tuple[str, str] | None = None) -> None:
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="cdpr-guard")
        ids = {}
        for ch in doc["channels"]:
            sid = w.register_schema(
                name=ch["schema_name"], encoding="jsonschema", data=json.dumps(ch["json_schema"]).encode()
            )
            ids[ch["topic"]] = w.register_channel(topic=ch["topic"], message_encoding="json", schema_id=sid)
        for k in range(3):
            for ch in doc["channels"]:
                msg = {f: value(f) for f in ch["required"] + ch["optional"]}
                if drop is not None and drop[0] == ch["topic"] and k == 2:
                    del msg[drop[1]]
                w.add_message(ids[ch["topic"]], log_time=k, publish_time=k, sequence=k, data=json.dumps(msg).encode())
        w.finish()


def test_listing_is_consistent() -> None:
    doc = listing()
    assert doc["log_format"] >= 2
    topics = [c["topic"] for c in doc["channels"]]
    assert len(set(topics)) == len(topics) and "/input" in topics and "/counters" in topics
    for ch in doc["channels"]:
        s = ch["json_schema"]
        assert s["title"] == ch["schema_name"]
        assert list(s["required"]) == ch["required"]
        assert set(s["properties"]) == set(ch["required"]) | set(ch["optional"])
        assert s["x-cdpr-guard"]["per_cycle"] == ch["per_cycle"]
    counters = next(c for c in doc["channels"] if c["topic"] == "/counters")
    # every core counter is logged (issue 13: /counters once dropped missed_samples)
    assert {"missed_samples", "session_changes", "publish_failures", "recorder_drops"} <= set(counters["required"])


def test_every_channel_and_field_reads_back(tmp_path: Path) -> None:
    doc = listing()
    p = tmp_path / "run.mcap"
    write_log(p, doc)
    log = cg.read_log(p)
    assert set(log) == {c["topic"] for c in doc["channels"]}
    for ch in doc["channels"]:
        cols = log[ch["topic"]]
        for f in ch["required"] + ch["optional"]:
            name = f[: -len("_bits")] if f.endswith("_bits") else f
            assert name in cols, (ch["topic"], f)
            assert len(cols[name]) == 3
    assert log["/input"]["angle"].dtype == np.float64 and np.all(log["/input"]["angle"] == 0.25)
    schema = read_schema(p)
    for ch in doc["channels"]:
        assert schema[ch["topic"]]["required"] == ch["required"]
        assert schema[ch["topic"]]["per_cycle"] == ch["per_cycle"]
        assert schema[ch["topic"]]["log_format"] == doc["log_format"]


def test_a_missing_required_field_is_an_error(tmp_path: Path) -> None:
    doc = listing()
    p = tmp_path / "run.mcap"
    write_log(p, doc, drop=("/counters", "missed_samples"))
    with pytest.raises(cg.LogError, match="missed_samples"):
        cg.read_log(p)
    # the other channels still read
    assert "/counters" not in cg.read_log(p, topics=["/input", "/command"])
