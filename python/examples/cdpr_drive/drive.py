"""The drive loop: one `EncoderSample` per period, the guard's commands taken per the contract.

Per cycle (period 1 ms by default, absolute deadlines; a late cycle is not made up with a
burst): drain the command subscriber (every frame validated: version, kind, CRC, body,
config hash, cable count; a command counts when it is newer than the last one of the same
guard session and answers one of the last 50 samples, `answers_seq` in `seq-50 ..= seq`,
`answers_seq = 0` answers none), run the state machine, compute the motor torques (own hold
/ flight controller in `Nominal`, the command's `torque_nm` while `FollowingGuard`, 0 with
brakes on in `LocalStop`), advance the plant one period, publish the sample, notify.

State machine (`docs/ipc.md`, "Joining from another language"): `Nominal` -> `FollowingGuard`
on the first counted `Recovery` / `Hold` command; any state -> `LocalStop` on a counted
`SafeStop`, or while following when no counted command arrived for `T_cmd`
(`--t-cmd-s`, default 0.020 s); `LocalStop` is latched.

Faults for tests: `--stall-at/--stall-s` (the process neither publishes nor reads for a
while: a frozen drive), `--exit-at` (`os._exit`, no clean-up: the node shows dead),
`--cut-at/--cut-cable` (the plant loses a cable: no tension, its drum turns freely).
At the end (or just before a hard exit) a JSON report is written to `--report`.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import secrets
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any

import iceoryx2 as iox2
import numpy as np

from . import plant, services, wire

COMMAND_MAX_AGE_SAMPLES = 50


def _new_session_id() -> int:
    while True:
        s = secrets.randbits(64)
        if s != 0:
            return s


class Drive:
    """One drive process: plant, controller, iceoryx2 ports, command bookkeeping."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        doc = wire.load_robot(args.robot)
        self.config_hash = wire.config_hash_of(doc)
        self.robot = plant.Robot.from_toml(doc)
        self.n = self.robot.n_cables
        self.plant = plant.Plant(self.robot)
        self.ctrl = plant.HoldController(self.robot)
        self.target = self.robot.home_m + np.array(args.move_by + [0.0] * (3 - len(args.move_by)))
        if self.robot.planar:
            self.target[2] = 0.0
        self.session_id = _new_session_id()
        self.seq = 0
        self.state = wire.DRIVE_NOMINAL
        self.last_cmd: wire.TensionCommand | None = None
        self.last_counted_ns = 0
        self.recent: deque[int] = deque(maxlen=COMMAND_MAX_AGE_SAMPLES + 1)
        self.node = services.create_node(args.node_name)
        self.svc = services.Services(self.node, args.instance, self.config_hash)
        self.sample_pub = self.svc.samples.publisher_builder().create()
        self.sample_notifier = (
            self.svc.sample_event.notifier_builder()
            .default_event_id(iox2.EventId.new(services.EVENT_NEW_FRAME))
            .create()
        )
        self.command_sub = self.svc.commands.subscriber_builder().create()
        self.command_listener = self.svc.command_event.listener_builder().create()
        self.frame = wire.EncoderSample()
        self.cmd_buf = wire.TensionCommand()
        self.t0_ns = time.monotonic_ns()
        self.last_publish_ns: int | None = None
        self.report: dict[str, Any] = {
            "robot": self.robot.name,
            "config_hash": wire.hash_hex(self.config_hash),
            "session_id": f"{self.session_id:016x}",
            "start_mono_ns": self.t0_ns,
            "samples_published": 0,
            "commands_received": 0,
            "commands_invalid": 0,
            "commands_invalid_reasons": {},
            "commands_repeated": 0,
            "commands_unanswered": 0,
            "commands_stale": 0,
            "commands_counted": 0,
            "max_answer_lag_samples": 0,
            "command_modes": {},
            "first_counted_command_mono_ns": None,
            "states": [{"t_mono_ns": self.t0_ns, "state": "nominal"}],
            "local_stop_reason": None,
            "local_stop_mono_ns": None,
            "stall_start_mono_ns": None,
            "stall_end_mono_ns": None,
            "stall_last_seq": None,
            "cut_mono_ns": None,
            "cut_cable": None,
            "exit_mono_ns": None,
            "late_cycles": 0,
            # longest time between two published samples outside a --stall, ns (a drive
            # starved by its host for longer than the guard's 100 ms watchdog is stale)
            "max_publish_gap_ns": 0,
            "rt": None,
            "max_position_error_m": 0.0,
        }

    # --- commands -------------------------------------------------------------------------

    def _count_reason(self, why: str) -> None:
        r = self.report["commands_invalid_reasons"]
        key = why.split(" ")[0]
        r[key] = r.get(key, 0) + 1

    def take_commands(self, now_ns: int) -> None:
        """Drains the command subscriber; applies every counted command in order."""
        while True:
            s = self.command_sub.receive()
            if s is None:
                break
            ctypes.memmove(ctypes.addressof(self.cmd_buf), s.payload_ptr, ctypes.sizeof(self.cmd_buf))
            s.delete()
            self.report["commands_received"] += 1
            c = self.cmd_buf
            try:
                wire.validate_command(c, self.config_hash, self.n)
            except wire.WireError as e:
                self.report["commands_invalid"] += 1
                self._count_reason(str(e))
                continue
            last = self.last_cmd
            if (
                last is not None
                and last.header.session_id == c.header.session_id
                and c.header.seq <= last.header.seq
            ):
                self.report["commands_repeated"] += 1
                continue
            if c.answers_seq == 0:
                self.report["commands_unanswered"] += 1
                continue
            if c.answers_seq > self.seq or self.seq - c.answers_seq > COMMAND_MAX_AGE_SAMPLES:
                self.report["commands_stale"] += 1
                continue
            lag = self.seq - c.answers_seq
            self.report["max_answer_lag_samples"] = max(self.report["max_answer_lag_samples"], lag)
            self.report["commands_counted"] += 1
            if self.report["first_counted_command_mono_ns"] is None:
                self.report["first_counted_command_mono_ns"] = now_ns
            mode = wire.CMD_MODE_NAMES[c.mode]
            modes = self.report["command_modes"]
            modes[mode] = modes.get(mode, 0) + 1
            self.last_cmd = wire.TensionCommand.from_buffer_copy(c)
            self.last_counted_ns = now_ns
            if self.state == wire.DRIVE_LOCAL_STOP:
                continue
            if c.mode == wire.CMD_SAFE_STOP:
                self.local_stop(now_ns, "safe_stop_command")
            elif c.mode in (wire.CMD_RECOVERY, wire.CMD_HOLD):
                if self.state != wire.DRIVE_FOLLOWING_GUARD:
                    self.set_state(wire.DRIVE_FOLLOWING_GUARD, now_ns)

    def set_state(self, st: int, now_ns: int) -> None:
        self.state = st
        name = {1: "nominal", 2: "following_guard", 3: "local_stop"}[st]
        self.report["states"].append({"t_mono_ns": now_ns, "state": name})

    def local_stop(self, now_ns: int, reason: str) -> None:
        self.set_state(wire.DRIVE_LOCAL_STOP, now_ns)
        self.plant.state.braked = True
        self.report["local_stop_reason"] = reason
        self.report["local_stop_mono_ns"] = now_ns

    # --- one cycle ------------------------------------------------------------------------

    def torques(self, t_s: float) -> np.ndarray:
        st = self.plant.state
        if self.state == wire.DRIVE_LOCAL_STOP:
            return np.zeros(self.n)
        if self.state == wire.DRIVE_FOLLOWING_GUARD and self.last_cmd is not None:
            return np.array(self.last_cmd.torque_nm[: self.n])
        a = self.args
        p_ref, v_ref, a_ref = plant.min_jerk(
            self.robot.home_m, self.target, a.move_s, t_s - a.move_at
        )
        err = float(np.linalg.norm(p_ref - st.p))
        self.report["max_position_error_m"] = max(self.report["max_position_error_m"], err)
        return self.ctrl.torques(st, p_ref, v_ref, a_ref)

    def publish(self, now_ns: int) -> None:
        f = self.frame
        ctypes.memset(ctypes.addressof(f), 0, ctypes.sizeof(f))
        self.seq += 1
        self.recent.append(self.seq)
        h = f.header
        h.version = wire.WIRE_VERSION
        h.kind = wire.KIND_SAMPLE
        h.flags = 0
        h.session_id = self.session_id
        h.seq = self.seq
        h.t_mono_ns = now_ns
        h.config_hash = self.config_hash
        f.n_cables = self.n
        f.drive_state = self.state
        beta, rate = self.plant.angles_rates()
        for i in range(self.n):
            f.angle_rad[i] = float(beta[i])
            f.rate_rad_s[i] = float(rate[i])
            f.tension_n[i] = float("nan")  # no tension sensors: flag bit 0 clear
            f.torque_nm[i] = float(self.plant.state.torque_nm[i])
        wire.seal(f)
        u = self.sample_pub.loan_uninit()
        u.write_payload(f).send()
        self.sample_notifier.notify()
        self.report["samples_published"] += 1
        if self.last_publish_ns is not None:
            gap = now_ns - self.last_publish_ns
            self.report["max_publish_gap_ns"] = max(self.report["max_publish_gap_ns"], gap)
        self.last_publish_ns = now_ns

    def write_report(self) -> None:
        if self.args.report:
            st = self.plant.state
            self.report["final_state"] = {1: "nominal", 2: "following_guard", 3: "local_stop"}[
                self.state
            ]
            self.report["final_position_m"] = [float(x) for x in st.p]
            self.report["last_seq"] = self.seq
            Path(self.args.report).write_text(json.dumps(self.report, indent=1))

    def run(self) -> int:
        a = self.args
        if a.ready_file:
            Path(a.ready_file).write_text(str(self.t0_ns))
        period_ns = int(round(a.period_s * 1e9))
        dt = a.period_s
        next_ns = time.monotonic_ns()
        stall_at = None if a.stall_at is None else self.t0_ns + int(a.stall_at * 1e9)
        stall_end = None if stall_at is None else stall_at + int(a.stall_s * 1e9)
        exit_at = None if a.exit_at is None else self.t0_ns + int(a.exit_at * 1e9)
        cut_at = None if a.cut_at is None else self.t0_ns + int(a.cut_at * 1e9)
        end_ns = self.t0_ns + int(a.duration * 1e9)
        t_cmd_ns = int(round(a.t_cmd_s * 1e9))
        cycle = 0
        while True:
            now = time.monotonic_ns()
            if now >= end_ns or services.termination_requested(self.node):
                break
            if exit_at is not None and now >= exit_at:
                self.report["exit_mono_ns"] = now
                self.report["exit_last_seq"] = self.seq
                self.write_report()
                sys.stdout.flush()
                os._exit(0)  # hard exit: no port / node clean-up
            if stall_at is not None and stall_end is not None and stall_at <= now < stall_end:
                self.report["stall_start_mono_ns"] = now
                self.report["stall_last_seq"] = self.seq
                time.sleep((stall_end - now) * 1e-9)  # frozen: neither reads nor publishes
                self.report["stall_end_mono_ns"] = time.monotonic_ns()
                self.last_publish_ns = None  # the stall is not a gap of the host
                stall_at = None
                next_ns = time.monotonic_ns()
                continue
            if cut_at is not None and now >= cut_at:
                self.plant.cut_cable(a.cut_cable)
                self.report["cut_mono_ns"] = now
                self.report["cut_cable"] = a.cut_cable
                cut_at = None
            self.take_commands(now)
            if (
                self.state == wire.DRIVE_FOLLOWING_GUARD
                and now - self.last_counted_ns > t_cmd_ns
            ):
                self.local_stop(now, "command_timeout")
            tau = self.torques(cycle * dt)
            self.plant.step(tau, dt)
            cycle += 1
            self.publish(time.monotonic_ns())
            next_ns += period_ns
            now = time.monotonic_ns()
            if now > next_ns + period_ns:
                self.report["late_cycles"] += 1
                next_ns = now  # no burst to catch up
            # the command event is drained, not waited on: a timed listener wait can return
            # a scheduler tick late, a sleep to the absolute deadline does not
            self.command_listener.try_wait()
            wait_ns = next_ns - time.monotonic_ns()
            if wait_ns > 0:
                time.sleep(wait_ns * 1e-9)
        self.write_report()
        return 0


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description="cdpr-guard drive written from docs/ipc.md")
    ap.add_argument("--robot", required=True, help="robot description TOML")
    ap.add_argument("--instance", default="default", help="iceoryx2 instance name")
    ap.add_argument("--node-name", default="cdpr-drive-py")
    ap.add_argument("--duration", type=float, default=5.0, help="run time, s")
    ap.add_argument("--period-s", type=float, default=0.001, help="drive period, s")
    ap.add_argument("--t-cmd-s", type=float, default=0.020, help="command timeout T_cmd, s")
    ap.add_argument(
        "--move-by",
        type=lambda s: [float(x) for x in s.split(",")],
        default=[0.0, 0.0, 0.0],
        help="fly from home to home + this offset (m, comma separated); default: hold",
    )
    ap.add_argument("--move-at", type=float, default=0.5, help="flight start, s")
    ap.add_argument("--move-s", type=float, default=2.0, help="flight duration, s")
    ap.add_argument("--stall-at", type=float, default=None, help="stall start, s")
    ap.add_argument("--stall-s", type=float, default=0.5, help="stall length, s")
    ap.add_argument("--exit-at", type=float, default=None, help="hard exit (os._exit), s")
    ap.add_argument("--cut-at", type=float, default=None, help="cut a cable at this time, s")
    ap.add_argument("--cut-cable", type=int, default=0, help="cable index for --cut-at")
    ap.add_argument("--report", default=None, help="JSON report path")
    ap.add_argument(
        "--ready-file",
        default=None,
        help="written (start time, ns) once every service and port is open and the clock runs",
    )
    ap.add_argument(
        "--rt-priority",
        type=int,
        default=0,
        help="try SCHED_FIFO at this priority (best effort; 0: no)",
    )
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    iox2.set_log_level(iox2.LogLevel.Warn)
    services.install_stop_handlers()
    wire.check_layout()
    args = parse_args(argv)
    rt = None
    if args.rt_priority > 0:
        # best effort: a drive is a real-time process, the guard's watchdog is 100 ms
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.rt_priority))
            rt = f"SCHED_FIFO {args.rt_priority}"
        except (OSError, AttributeError) as e:
            rt = f"not obtained: {e}"
    d = Drive(args)
    d.report["rt"] = rt
    return d.run()


if __name__ == "__main__":
    raise SystemExit(main())
