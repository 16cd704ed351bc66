"""The reference frames of `docs/ipc.md` ("Reference vectors"): the same field values are
built by `crates/cdpr-wire/tests/reference_vectors.rs` (Rust), by
`crates/cdpr-wire/include/cdpr_wire_check.c` (C) and here, and each side checks the CRC
against the documented constant."""

from __future__ import annotations

from . import wire

REF_CONFIG_HASH = 0x95305152DB29D3C5  # stadium_camera.toml


def reference_sample() -> wire.EncoderSample:
    f = wire.EncoderSample()
    h = f.header
    h.version, h.kind, h.flags = wire.WIRE_VERSION, wire.KIND_SAMPLE, wire.FLAG_TENSION_MEASURED
    h.session_id, h.seq, h.t_mono_ns = 0x0123456789ABCDEF, 42, 1_000_000_007
    h.config_hash = REF_CONFIG_HASH
    f.n_cables, f.drive_state = 4, wire.DRIVE_NOMINAL
    for i in range(4):
        f.angle_rad[i] = 0.125 * (i + 1)
        f.rate_rad_s[i] = -0.5 * (i + 1)
        f.tension_n[i] = 1000.0 + i
        f.torque_nm[i] = 150.25 + i
    wire.seal(f)
    return f


def reference_command() -> wire.TensionCommand:
    f = wire.TensionCommand()
    h = f.header
    h.version, h.kind = wire.WIRE_VERSION, wire.KIND_COMMAND
    h.session_id, h.seq, h.t_mono_ns = 0xFEDCBA9876543210, 7, 2_000_000_000
    h.config_hash = REF_CONFIG_HASH
    f.mode, f.n_cables, f.answers_seq = wire.CMD_HOLD, 4, 41
    for i in range(4):
        f.tension_n[i] = 500.0 + i
        f.torque_nm[i] = 75.5 + i
    wire.seal(f)
    return f


def reference_status() -> wire.SupervisorStatus:
    f = wire.SupervisorStatus()
    h = f.header
    h.version, h.kind = wire.WIRE_VERSION, wire.KIND_STATUS
    h.session_id, h.seq, h.t_mono_ns = 0xFEDCBA9876543210, 8, 2_000_000_500
    h.config_hash = REF_CONFIG_HASH
    f.mode, f.detected_cable, f.plan_kind, f.n_cables = 2, -1, 1, 4
    f.ready_mask, f.alarm_flags = 0b1111, wire.ALARM_STALE_SAMPLES | wire.ALARM_DRIVE_DEAD
    for i, k in enumerate((2, 2, 3, 4)):
        f.readiness_kind[i] = k
        f.margin[i] = 0.5 * (i + 1)
    f.invalid_samples, f.gaps, f.duplicates, f.deadline_misses, f.commands_sent = 1, 2, 3, 4, 5
    pose = ((0.25, -0.5, 1.75), (0.125, 0.0, -0.0625), (0.0, 0.0, 0.5), (-0.25, 0.125, 1.0))
    for k in range(3):
        f.position_m[k] = pose[0][k]
        f.velocity_m_s[k] = pose[1][k]
        f.orientation_rad[k] = pose[2][k]
        f.angular_rate_rad_s[k] = pose[3][k]
    wire.seal(f)
    return f
