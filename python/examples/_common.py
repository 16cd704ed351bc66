"""Shared helpers of the example scripts: output folder and repository paths."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parents[2]
CONFIGS = REPO / "configs" / "robots"


def out_dir(description: str) -> Path:
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--out", default="out/figures", help="output folder for the PNG files")
    d = Path(ap.parse_args().out)
    d.mkdir(parents=True, exist_ok=True)
    return d
