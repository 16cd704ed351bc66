"""An observer of the guard: subscribes to the status and command services (never to the
samples service: the guard counts every live node on the samples service as a drive, so an
observer there would hide the drive's death) and writes what it saw as JSON.

Recorded per run: status frames (CRC-checked) with the guard's `t_mono_ns` of the first
frame in each mode and of the first frame carrying each alarm bit, every change of the alarm
flags, the last counters; command
frames (CRC-checked), their modes, and the `answers_seq` sequence (repeats on ticks without a
sample).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import time
from pathlib import Path
from typing import Any

import iceoryx2 as iox2

from . import services, wire

ALARM_NAMES = {
    wire.ALARM_NO_RECOVERY: "no_recovery",
    wire.ALARM_STALE_SAMPLES: "stale_samples",
    wire.ALARM_INVALID_INPUT: "invalid_input",
    wire.ALARM_FOREIGN_SESSION: "foreign_session",
    wire.ALARM_DRIVE_DEAD: "drive_dead",
    wire.ALARM_FALLBACK: "fallback",
}


def observe(args: argparse.Namespace) -> dict[str, Any]:
    h = wire.config_hash(args.robot)
    n_cables = len(wire.load_robot(args.robot)["cables"])
    node = services.create_node("cdpr-observer-py")
    nm = services.names(args.instance)
    status = services.open_pubsub(
        node, nm["status"], wire.SupervisorStatus, services.STATUS_QOS, h
    )
    commands = services.open_pubsub(
        node, nm["commands"], wire.TensionCommand, services.COMMANDS_QOS, h
    )
    status_sub = status.subscriber_builder().create()
    command_sub = commands.subscriber_builder().create()
    st = wire.SupervisorStatus()
    cmd = wire.TensionCommand()
    rep: dict[str, Any] = {
        "status_frames": 0,
        "status_crc_errors": 0,
        "status_n_cables": {},
        "mode_first_mono_ns": {},
        "alarm_first_mono_ns": {},
        # [guard t_mono_ns, alarm_flags] whenever the flags change (from 0 at start)
        "alarm_changes": [],
        "detected_cable": None,
        "detected_mono_ns": None,
        "modes_in_order": [],
        "last_counters": None,
        "command_frames": 0,
        "command_crc_errors": 0,
        "command_modes": {},
        "command_mode_first_mono_ns": {},
        "commands_repeating_answers_seq": 0,
        "commands_max_answers_seq": 0,
        # [guard t_mono_ns, answers_seq, mode code] of every valid command
        "commands": [],
    }
    last_answer = None
    last_alarms = 0
    end = time.monotonic_ns() + int(args.duration * 1e9)
    while time.monotonic_ns() < end and not services.termination_requested(node):
        got = False
        while (s := status_sub.receive()) is not None:
            got = True
            ctypes.memmove(ctypes.addressof(st), s.payload_ptr, ctypes.sizeof(st))
            s.delete()
            rep["status_frames"] += 1
            try:
                wire.validate_status(st)
            except wire.WireError:
                rep["status_crc_errors"] += 1
                continue
            t = st.header.t_mono_ns
            mode = wire.STATUS_MODE_NAMES[st.mode]
            key = str(st.n_cables)
            rep["status_n_cables"][key] = rep["status_n_cables"].get(key, 0) + 1
            if mode not in rep["mode_first_mono_ns"]:
                rep["mode_first_mono_ns"][mode] = t
            if not rep["modes_in_order"] or rep["modes_in_order"][-1] != mode:
                rep["modes_in_order"].append(mode)
            if st.detected_cable >= 0 and rep["detected_cable"] is None:
                rep["detected_cable"] = int(st.detected_cable)
                rep["detected_mono_ns"] = int(t)
            if st.alarm_flags != last_alarms:
                rep["alarm_changes"].append([int(t), int(st.alarm_flags)])
                last_alarms = st.alarm_flags
            for bit, name in ALARM_NAMES.items():
                if st.alarm_flags & bit and name not in rep["alarm_first_mono_ns"]:
                    rep["alarm_first_mono_ns"][name] = t
            rep["last_counters"] = {
                k: int(getattr(st, k))
                for k in ("invalid_samples", "gaps", "duplicates", "deadline_misses", "commands_sent")
            }
        while (s := command_sub.receive()) is not None:
            got = True
            ctypes.memmove(ctypes.addressof(cmd), s.payload_ptr, ctypes.sizeof(cmd))
            s.delete()
            rep["command_frames"] += 1
            try:
                wire.validate_command(cmd, h, n_cables)
            except wire.WireError:
                rep["command_crc_errors"] += 1
                continue
            mode = wire.CMD_MODE_NAMES[cmd.mode]
            rep["command_modes"][mode] = rep["command_modes"].get(mode, 0) + 1
            rep["command_mode_first_mono_ns"].setdefault(mode, cmd.header.t_mono_ns)
            if last_answer is not None and cmd.answers_seq == last_answer and cmd.answers_seq:
                rep["commands_repeating_answers_seq"] += 1
            last_answer = cmd.answers_seq
            rep["commands"].append([int(cmd.header.t_mono_ns), int(cmd.answers_seq), int(cmd.mode)])
            rep["commands_max_answers_seq"] = max(rep["commands_max_answers_seq"], cmd.answers_seq)
        if not got:
            time.sleep(0.0005)
    return rep


def main(argv: list[str] | None = None) -> int:
    iox2.set_log_level(iox2.LogLevel.Warn)
    services.install_stop_handlers()
    ap = argparse.ArgumentParser(description="observe the cdpr-guard status and commands")
    ap.add_argument("--robot", required=True)
    ap.add_argument("--instance", default="default")
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--report", required=True)
    args = ap.parse_args(argv)
    rep = observe(args)
    Path(args.report).write_text(json.dumps(rep, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
