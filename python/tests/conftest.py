"""Shared fixtures: robot configs, the Rust reference binary (bit-for-bit checks)."""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parents[2]
CONFIGS = REPO / "configs" / "robots"


def config(name: str) -> str:
    return str(CONFIGS / f"{name}.toml")


def bits(x: Any) -> Any:
    """Floats (scalars, arrays, nested lists) -> IEEE-754 bit patterns (ints)."""
    if x is None:
        return None
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0:
        return struct.unpack("<Q", struct.pack("<d", float(a)))[0]
    return [int(v) for v in a.reshape(-1).view(np.uint64)]


def unbits(x: Any) -> Any:
    if isinstance(x, list):
        return np.array(x, dtype=np.uint64).view(np.float64)
    return struct.unpack("<d", struct.pack("<Q", x))[0]


def matrix(s: np.ndarray) -> dict[str, Any]:
    s = np.asarray(s, dtype=np.float64)
    return {"n": s.shape[0], "m": s.shape[1], "data": bits(np.ascontiguousarray(s))}


def same_bits(a: Any, b: Any) -> bool:
    """Bit-for-bit equality (NaN payloads included)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    b = np.asarray(b, dtype=np.float64).reshape(-1)
    return a.shape == b.shape and bool(np.all(a.view(np.uint64) == b.view(np.uint64)))


class Reference:
    """Runs `cargo run --example refgen` (the Rust crates called directly) on a batch."""

    def __init__(self) -> None:
        self.cmd: list[str] | None = None
        exe = os.environ.get("CDPR_GUARD_REFGEN")
        if exe:
            self.cmd = [exe]
        elif shutil.which("cargo") and (REPO / "Cargo.toml").exists():
            self.cmd = ["cargo", "run", "--quiet", "-p", "cdpr-guard-py", "--example", "refgen"]

    def __call__(self, requests: list[dict[str, Any]]) -> list[dict[str, Any]]:
        if self.cmd is None:
            pytest.skip("reference values need cargo and the repository checkout")
        out = subprocess.run(
            self.cmd, input=json.dumps(requests), capture_output=True, text=True, cwd=REPO, check=False
        )
        if out.returncode != 0:
            raise RuntimeError(f"refgen failed: {out.stderr[-4000:]}")
        return json.loads(out.stdout)  # type: ignore[no-any-return]


@pytest.fixture(scope="session")
def reference() -> Reference:
    return Reference()
