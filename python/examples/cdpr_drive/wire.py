"""The cdpr-guard wire frames, CRC and robot config hash, from `docs/ipc.md`.

Frames are ctypes structures laid out exactly as the contract's tables (little-endian,
8-byte aligned, no padding); `check_layout()` asserts every offset. The CRC is zlib's CRC-32
over every byte except the four CRC bytes at offset 40. The config hash is the first 8 bytes
(little-endian u64) of SHA-256 over the canonical serialisation of the robot description
(section "Robot config hash" of `docs/ipc.md`), computed here from the TOML file.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import struct
import sys
import zlib
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - the contract's drive needs Python >= 3.11 for tomllib
    raise ImportError("cdpr_drive needs Python >= 3.11 (tomllib)")

MAX_CABLES = 12
WIRE_VERSION = 2
KIND_SAMPLE = 1
KIND_COMMAND = 2
KIND_STATUS = 3
FLAG_TENSION_MEASURED = 1 << 0
CRC_OFFSET = 40

# EncoderSample.drive_state
DRIVE_NOMINAL = 1
DRIVE_FOLLOWING_GUARD = 2
DRIVE_LOCAL_STOP = 3
# TensionCommand.mode
CMD_MONITOR = 1
CMD_RECOVERY = 2
CMD_HOLD = 3
CMD_SAFE_STOP = 4
CMD_MODE_NAMES = {1: "monitor", 2: "recovery", 3: "hold", 4: "safe_stop"}
# SupervisorStatus.mode
STATUS_MODE_NAMES = {
    1: "disarmed",
    2: "monitor",
    3: "recovery",
    4: "hold",
    5: "safe_stop",
    6: "fault",
}
# SupervisorStatus.alarm_flags
ALARM_NO_RECOVERY = 1 << 0
ALARM_STALE_SAMPLES = 1 << 1
ALARM_INVALID_INPUT = 1 << 2
ALARM_FOREIGN_SESSION = 1 << 3
ALARM_DRIVE_DEAD = 1 << 4
ALARM_FALLBACK = 1 << 5

F64x12 = ctypes.c_double * MAX_CABLES
F64x3 = ctypes.c_double * 3


class WireError(ValueError):
    """A frame failed validation (version, kind, CRC, body or robot check)."""


class ConfigHashError(ValueError):
    """A robot file is not a description this module can hash (missing / wrong field)."""


class FrameHeader(ctypes.Structure):
    """Header of every frame (48 bytes)."""

    _fields_ = [
        ("version", ctypes.c_uint16),
        ("kind", ctypes.c_uint16),
        ("flags", ctypes.c_uint32),
        ("session_id", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("t_mono_ns", ctypes.c_uint64),
        ("config_hash", ctypes.c_uint64),
        ("crc32", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]


class EncoderSample(ctypes.Structure):
    """Drive -> guard, 440 bytes; iceoryx2 type name `cdpr_wire::EncoderSample.v1`."""

    _fields_ = [
        ("header", FrameHeader),
        ("n_cables", ctypes.c_uint32),
        ("drive_state", ctypes.c_uint32),
        ("angle_rad", F64x12),
        ("rate_rad_s", F64x12),
        ("tension_n", F64x12),
        ("torque_nm", F64x12),
    ]

    @staticmethod
    def type_name() -> str:
        return "cdpr_wire::EncoderSample.v1"


class TensionCommand(ctypes.Structure):
    """Guard -> drive, 256 bytes; iceoryx2 type name `cdpr_wire::TensionCommand.v1`."""

    _fields_ = [
        ("header", FrameHeader),
        ("mode", ctypes.c_uint32),
        ("n_cables", ctypes.c_uint32),
        ("answers_seq", ctypes.c_uint64),
        ("tension_n", F64x12),
        ("torque_nm", F64x12),
    ]

    @staticmethod
    def type_name() -> str:
        return "cdpr_wire::TensionCommand.v1"


class SupervisorStatus(ctypes.Structure):
    """Guard -> observers, 320 bytes; type name `cdpr_wire::SupervisorStatus.v2`."""

    _fields_ = [
        ("header", FrameHeader),
        ("mode", ctypes.c_uint32),
        ("detected_cable", ctypes.c_int32),
        ("plan_kind", ctypes.c_uint32),
        ("n_cables", ctypes.c_uint32),
        ("ready_mask", ctypes.c_uint32),
        ("alarm_flags", ctypes.c_uint32),
        ("readiness_kind", ctypes.c_uint8 * MAX_CABLES),
        ("reserved", ctypes.c_uint32),
        ("margin", F64x12),
        ("invalid_samples", ctypes.c_uint64),
        ("gaps", ctypes.c_uint64),
        ("duplicates", ctypes.c_uint64),
        ("deadline_misses", ctypes.c_uint64),
        ("commands_sent", ctypes.c_uint64),
        ("position_m", F64x3),
        ("velocity_m_s", F64x3),
        ("orientation_rad", F64x3),
        ("angular_rate_rad_s", F64x3),
    ]

    @staticmethod
    def type_name() -> str:
        return "cdpr_wire::SupervisorStatus.v2"


Frame = EncoderSample | TensionCommand | SupervisorStatus

# (field, offset, size) of the tables in docs/ipc.md
LAYOUT: dict[type, tuple[int, list[tuple[str, int, int]]]] = {
    FrameHeader: (
        48,
        [
            ("version", 0, 2),
            ("kind", 2, 2),
            ("flags", 4, 4),
            ("session_id", 8, 8),
            ("seq", 16, 8),
            ("t_mono_ns", 24, 8),
            ("config_hash", 32, 8),
            ("crc32", 40, 4),
            ("reserved", 44, 4),
        ],
    ),
    EncoderSample: (
        440,
        [
            ("header", 0, 48),
            ("n_cables", 48, 4),
            ("drive_state", 52, 4),
            ("angle_rad", 56, 96),
            ("rate_rad_s", 152, 96),
            ("tension_n", 248, 96),
            ("torque_nm", 344, 96),
        ],
    ),
    TensionCommand: (
        256,
        [
            ("header", 0, 48),
            ("mode", 48, 4),
            ("n_cables", 52, 4),
            ("answers_seq", 56, 8),
            ("tension_n", 64, 96),
            ("torque_nm", 160, 96),
        ],
    ),
    SupervisorStatus: (
        320,
        [
            ("header", 0, 48),
            ("mode", 48, 4),
            ("detected_cable", 52, 4),
            ("plan_kind", 56, 4),
            ("n_cables", 60, 4),
            ("ready_mask", 64, 4),
            ("alarm_flags", 68, 4),
            ("readiness_kind", 72, 12),
            ("reserved", 84, 4),
            ("margin", 88, 96),
            ("invalid_samples", 184, 8),
            ("gaps", 192, 8),
            ("duplicates", 200, 8),
            ("deadline_misses", 208, 8),
            ("commands_sent", 216, 8),
            ("position_m", 224, 24),
            ("velocity_m_s", 248, 24),
            ("orientation_rad", 272, 24),
            ("angular_rate_rad_s", 296, 24),
        ],
    ),
}


def check_layout() -> None:
    """Raises `AssertionError` unless every struct matches the documented layout."""
    for cls, (size, fields) in LAYOUT.items():
        if ctypes.sizeof(cls) != size or ctypes.alignment(cls) != 8:
            raise AssertionError(f"{cls.__name__}: size {ctypes.sizeof(cls)} != {size}")
        for name, off, sz in fields:
            d = getattr(cls, name)
            if (d.offset, d.size) != (off, sz):
                raise AssertionError(f"{cls.__name__}.{name}: {(d.offset, d.size)} != {(off, sz)}")


def frame_bytes(f: Frame) -> bytes:
    """The frame's byte image (its memory on a little-endian machine)."""
    return ctypes.string_at(ctypes.addressof(f), ctypes.sizeof(f))


def crc_of(image: bytes) -> int:
    """CRC-32 (zlib) over `image` without the four CRC bytes at offset 40."""
    return zlib.crc32(image[CRC_OFFSET + 4 :], zlib.crc32(image[:CRC_OFFSET])) & 0xFFFFFFFF


def seal(f: Frame) -> None:
    """Computes and stores the CRC; call after every other field is written."""
    f.header.crc32 = crc_of(frame_bytes(f))


def validate_command(c: TensionCommand, config_hash: int, n_cables: int) -> None:
    """`Frame::validate()` + `check_robot()` of the contract for a command.

    Raises `WireError` naming the first failure (version, kind, CRC, n_cables, mode,
    non-finite value, config hash, cable count).
    """
    h = c.header
    if h.version != WIRE_VERSION:
        raise WireError(f"version {h.version}")
    if h.kind != KIND_COMMAND:
        raise WireError(f"kind {h.kind}")
    computed = crc_of(frame_bytes(c))
    if h.crc32 != computed:
        raise WireError(f"crc stored {h.crc32:#010x} computed {computed:#010x}")
    if not 1 <= c.n_cables <= MAX_CABLES:
        raise WireError(f"n_cables {c.n_cables}")
    if c.mode not in CMD_MODE_NAMES:
        raise WireError(f"mode {c.mode}")
    for name in ("tension_n", "torque_nm"):
        arr = getattr(c, name)
        for i in range(c.n_cables):
            v = arr[i]
            if v != v or v in (float("inf"), float("-inf")):
                raise WireError(f"non-finite {name}[{i}]")
    if h.config_hash != config_hash:
        raise WireError(f"config hash {h.config_hash:016x} != {config_hash:016x}")
    if c.n_cables != n_cables:
        raise WireError(f"n_cables {c.n_cables} != {n_cables}")


def validate_status(s: SupervisorStatus) -> None:
    """Transport checks of a status frame (version, kind, CRC, mode code)."""
    h = s.header
    if h.version != WIRE_VERSION or h.kind != KIND_STATUS:
        raise WireError(f"version {h.version} kind {h.kind}")
    computed = crc_of(frame_bytes(s))
    if h.crc32 != computed:
        raise WireError(f"crc stored {h.crc32:#010x} computed {computed:#010x}")
    if s.mode not in STATUS_MODE_NAMES:
        raise WireError(f"status mode {s.mode}")


# --- robot config hash -------------------------------------------------------------------

_MOTIONS = {
    # name: (point_dim, dof, rigid)
    "planar_point_mass": (2, 2, False),
    "planar_rigid_body": (2, 3, True),
    "spatial_point_mass": (3, 3, False),
    "spatial_rigid_body": (3, 6, True),
}


def _num(t: dict[str, Any], key: str, where: str) -> float:
    v = t.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigHashError(f"{where}{key}: missing or not a number")
    return float(v)


def _vec(t: dict[str, Any], key: str, dim: int, where: str) -> list[float]:
    v = t.get(key)
    if not isinstance(v, list) or len(v) != dim:
        raise ConfigHashError(f"{where}{key}: expected {dim} numbers")
    out = [float(x) for x in v] + [0.0] * (3 - dim)
    return out


def canonical_bytes(robot: dict[str, Any]) -> bytes:
    """The canonical serialisation of a parsed robot TOML (docs/ipc.md, "Robot config hash").

    The file must be one the guard accepts (validation is the guard's job); this function
    only fails on fields it needs.
    """
    def put_str(s: str) -> bytes:
        b = s.encode("utf-8")
        return struct.pack("<Q", len(b)) + b

    motion = robot.get("motion")
    if motion not in _MOTIONS:
        raise ConfigHashError(f"motion: {motion!r}")
    dim, dof, rigid = _MOTIONS[motion]
    plat = robot.get("platform", {})
    cables = robot.get("cables", [])
    spts = robot.get("safe_points", [])
    box = robot.get("collision_box", {})
    nums: list[float] = [_num(plat, "mass_kg", "platform.")]
    # 3x3 inertia in column-major order (zeros for point masses)
    inertia = [[0.0] * 3 for _ in range(3)]
    if motion == "planar_rigid_body":
        inertia[2][2] = _num(plat, "inertia_zz_kg_m2", "platform.")
    elif motion == "spatial_rigid_body":
        rows = plat.get("inertia_in_platform_kg_m2")
        if not isinstance(rows, list) or len(rows) != 3:
            raise ConfigHashError("platform.inertia_in_platform_kg_m2: expected 3x3")
        for i, row in enumerate(rows):
            if not isinstance(row, list) or len(row) != 3:
                raise ConfigHashError("platform.inertia_in_platform_kg_m2: expected 3x3")
            for j in range(3):
                inertia[i][j] = float(row[j])
    nums += [inertia[i][j] for j in range(3) for i in range(3)]
    nums += _vec(plat, "gravity_in_world_m_s2", dim, "platform.")
    home = robot.get("home_pose")
    if not isinstance(home, list) or len(home) != dof:
        raise ConfigHashError(f"home_pose: expected {dof} numbers")
    nums += [float(x) for x in home]
    nums += _vec(box, "min_corner_in_world_m", dim, "collision_box.")
    nums += _vec(box, "max_corner_in_world_m", dim, "collision_box.")
    gravity = _vec(plat, "gravity_in_world_m_s2", dim, "platform.")
    g_norm = math.sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2])
    counterweights: list[tuple[int, float]] = []
    for k, c in enumerate(cables):
        w = f"cables[{k}]."
        nums += _vec(c, "anchor_in_world_m", dim, w)
        nums += _vec(c, "attachment_in_platform_m", dim, w)
        kind = c.get("kind", "winch")
        if kind == "counterweight":
            # docs/ipc.md item 7: the derived winch numbers of a constant-tension cable
            m3 = _num(c, "counterweight_mass_kg", w)
            counterweights.append((k, m3))
            t = m3 * g_norm
            nums += [t, t, 1.0, m3, 0.0, 0.0]
        elif kind == "winch":
            for key in (
                "tension_min_n",
                "tension_max_n",
                "drum_radius_m",
                "winch_inertia_kg_m2",
                "winch_damping_nm_s_per_rad",
                "encoder_counts_per_rev",
            ):
                nums.append(_num(c, key, w))
        else:
            raise ConfigHashError(f"{w}kind: {kind!r}")
        for key in ("axial_stiffness_n", "axial_damping_n_s"):
            nums.append(_num(c, key, w))
    for k, p in enumerate(spts):
        nums += _vec(p, "position_in_world_m", dim, f"safe_points[{k}].")
    out = bytearray(b"cdpr-model robot v1")
    out += put_str(str(robot.get("name", "")))
    out += put_str(motion)
    out += struct.pack("<Q", len(cables))
    for v in nums:
        out += struct.pack("<d", 0.0 if v == 0.0 else v)  # -0.0 -> +0.0
    for k, c in enumerate(cables):
        out += put_str(str(c.get("name", f"cable{k}")))
    for p in spts:
        out += put_str(str(p["name"]))
    if counterweights:
        out += b"counterweights"
        for k, m3 in counterweights:
            out += struct.pack("<Q", k) + struct.pack("<d", m3)
    return bytes(out)


def config_hash_of(robot: dict[str, Any]) -> int:
    """First 8 bytes (little-endian u64) of SHA-256 over `canonical_bytes(robot)`."""
    d = hashlib.sha256(canonical_bytes(robot)).digest()
    return int.from_bytes(d[:8], "little")


def load_robot(path: str | Path) -> dict[str, Any]:
    """Parses a robot TOML file."""
    with open(path, "rb") as f:
        return tomllib.load(f)


def config_hash(path: str | Path) -> int:
    """The robot config hash of a TOML file."""
    return config_hash_of(load_robot(path))


def hash_hex(h: int) -> str:
    """The attribute value: 16 lower-case hex digits."""
    return f"{h:016x}"
