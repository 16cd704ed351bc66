"""read_log on a real MCAP file, the plot geometry, and the stubs against the module."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import config
from mcap.writer import Writer

import cdpr_guard as cg
from cdpr_guard import plot


def write_mcap(path: Path, n: int) -> list[float]:
    vals = [0.5, -0.0, float("nan"), 5e-324, 1.0 / 3.0]
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="cdpr_guard.input", encoding="jsonschema", data=b"{}")
        cin = w.register_channel(topic="/input", message_encoding="json", schema_id=sid)
        cmd = w.register_channel(topic="/command", message_encoding="json", schema_id=sid)
        for k in range(n):
            b = [int(np.float64(v).view(np.uint64)) for v in vals]
            w.add_message(cin, log_time=k * 1000, publish_time=k * 1000, data=json.dumps({"now_ns": k * 1000, "angle_bits": b, "has_sample": True}).encode())
            w.add_message(cmd, log_time=k * 1000, publish_time=k * 1000, data=json.dumps({"seq": k, "tension_n": [1.0 * k, 2.0], "mode": {"kind": "Monitor"}}).encode())
        w.finish()
    return vals


def test_read_log(tmp_path: Path) -> None:
    p = tmp_path / "run.mcap"
    vals = write_mcap(p, 7)
    log = cg.read_log(p)
    assert set(log) == {"/input", "/command"}
    inp = log["/input"]
    assert inp["angle"].shape == (7, 5) and inp["angle"].dtype == np.float64
    assert np.all(inp["angle"].view(np.uint64) == np.array(vals).view(np.uint64))  # bit for bit, NaN and -0.0 included
    np.testing.assert_array_equal(inp["log_time_ns"], np.arange(7) * 1000)
    np.testing.assert_array_equal(log["/command"]["tension_n"][:, 0], np.arange(7.0))
    assert list(log["/command"]["mode.kind"]) == ["Monitor"] * 7
    assert set(cg.read_log(p, topics=["/command"])) == {"/command"}
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    with pytest.raises(cg.LogError):
        cg.read_log(bad)
    with pytest.raises(cg.LogError):
        cg.read_log(tmp_path / "missing.mcap")


def test_polygon_is_the_zonotope() -> None:
    p = np.array([0.5, 0.3])
    anchors = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    s = ((anchors - p) / np.linalg.norm(anchors - p, axis=1, keepdims=True)).T
    v = plot.zonotope_vertices(s, 20.0, 70.0)
    z = cg.wrench_zonotope(s, 20.0, 70.0)
    # every hull vertex lies on the H-representation boundary, inside all half-spaces
    slack = z.offsets[None, :] - v @ z.normals.T
    assert np.all(slack >= -1e-9) and np.all(np.min(np.abs(slack), axis=1) < 1e-9)
    assert len(v) == z.normals.shape[0]  # a 2-D zonotope with 4 generators has 8 vertices and 8 edges
    fig = plot.wrench_polygon(s, 20.0, 70.0, np.array([np.cos(0.75 * np.pi), np.sin(0.75 * np.pi)]))
    assert len(fig.axes) == 1


def test_plots_build() -> None:
    r = cg.Robot.from_toml(config("stadium_camera"))
    plan = cg.EllipsePlanner(r, 3).plan([84.26, -57.48, -13.53], [6.35, -3.53, -0.79])
    f1 = plot.recovery_path(plan, r)
    f2 = plot.tension_profile(plan, tension_max=12_000.0)
    lines = f2.axes[0].get_lines()
    assert len(lines) >= 3  # three intact cables
    f3 = plot.force_map(cg.Robot.from_toml(config("planar_square_4")), broken_cable=0, grid=12)
    assert f1 is not None and f3 is not None


def test_stubs_match_the_module() -> None:
    out = subprocess.run([sys.executable, "-m", "mypy.stubtest", "cdpr_guard._native"], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stdout + out.stderr


def test_all_is_curated() -> None:
    for name in cg.__all__:
        assert hasattr(cg, name)
    assert "read_log" in cg.__all__ and "Robot" in cg.__all__
