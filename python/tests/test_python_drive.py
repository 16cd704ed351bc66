"""The Python drive (`python/examples/cdpr_drive`, iceoryx2 + numpy, written from
`docs/ipc.md`) against the real daemon (`cdpr-guard run`), as an integrator would run it.

- the contract page's reference vectors hold for the Python implementation (config hash
  from the TOML, frame CRCs with zlib), and the Python config hash equals the one the Rust
  binary prints for every shipped robot;
- both start orders (guard first, drive first) x two faults (a 1 s stall after a short
  flight, a hard exit while holding): the guard starts, accepts samples, reaches `Monitor`
  and sees no break; every command the drive and an
  observer receive is CRC-valid and the drive's counted commands answer one of its last 50
  samples; after a stall the guard is in `SafeStop` (stale samples) while the drive is still
  frozen, kept publishing commands that repeat the last `answers_seq`, and the drive stops
  locally on the `SafeStop` it reads when it resumes; after a hard exit the guard flags the
  drive dead and goes to `SafeStop`;
- a cable cut on the Python plant (stadium_camera: ellipse, planar_square_4: linear): the
  guard names it and flies the recovery, the drive
  applies the guard's torques; SIGKILL of the guard: the drive stops on its `T_cmd`;
- a drive first that follows the old page (no notifier event ids) stops the guard with
  `IncompatibleNotifierDroppedEvent`.

The daemon binary is built with `cargo build -p cdpr-guard --bin cdpr-guard` (or taken from
`CDPR_GUARD_BIN`).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "python" / "examples"
ROBOTS = REPO / "configs" / "robots"
DOC = REPO / "docs" / "ipc.md"
sys.path.insert(0, str(EXAMPLES))

from cdpr_drive import vectors, wire  # noqa: E402

STADIUM = ROBOTS / "stadium_camera.toml"
# best-effort SCHED_FIFO of the drive (below the guard's 80)
DRIVE_RT_PRIORITY = 40
# a drive whose host did not run it for this long starved the guard's 100 ms watchdog
STARVED_NS = 90_000_000
ATTEMPTS = 3
FLIGHT_M = (10.0, -5.0, 2.0)


def starved(drive: dict[str, Any]) -> bool:
    """`True` when the host did not let the drive publish for longer than the guard's
    stale watchdog allows (outside its own --stall): the run did not test the contract.
    As the two-process e2e test does, such an attempt is re-run, at most twice, and only for
    that reason (measured by the drive itself)."""
    return int(drive["max_publish_gap_ns"]) > STARVED_NS


@pytest.fixture(scope="module")
def guard_bin() -> Path:
    env = os.environ.get("CDPR_GUARD_BIN")
    if env:
        return Path(env)
    subprocess.run(
        ["cargo", "build", "-q", "-p", "cdpr-guard", "--bin", "cdpr-guard"],
        cwd=REPO,
        check=True,
    )
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    if not target.is_absolute():
        target = REPO / target
    return target / "debug" / "cdpr-guard"


# --- the page's reference vectors --------------------------------------------------------


def test_layout_matches_the_page() -> None:
    wire.check_layout()
    text = DOC.read_text()
    # every field row of the three frame tables: offset, size, field name
    for cls, title in [
        (wire.EncoderSample, "### `EncoderSample`"),
        (wire.TensionCommand, "### `TensionCommand`"),
        (wire.SupervisorStatus, "### `SupervisorStatus`"),
        (wire.FrameHeader, "### Header"),
    ]:
        section = text[text.index(title) :].split("\n### ")[0].split("\n## ")[0]
        rows = re.findall(r"^\| (\d+) \| (\d+) \| [^|]+ \| `(\w+)` \|", section, re.M)
        assert len(rows) == len(cls._fields_), title
        for off, size, name in rows:
            d = getattr(cls, name)
            assert (d.offset, d.size) == (int(off), int(size)), (title, name)


def test_frame_crcs_match_the_page() -> None:
    text = DOC.read_text()
    section = text[text.index("## Reference vectors (frames)") :].split("\n## ")[0]
    documented = {
        name: int(crc, 16)
        for name, crc in re.findall(r"^\| `(\w+)` \|.*\| `(0x[0-9a-f]{8})` \|$", section, re.M)
    }
    built = {
        "EncoderSample": vectors.reference_sample(),
        "TensionCommand": vectors.reference_command(),
        "SupervisorStatus": vectors.reference_status(),
    }
    assert documented.keys() == built.keys()
    for name, frame in built.items():
        assert frame.header.crc32 == documented[name], name
        # one flipped bit anywhere but the CRC field changes the CRC
        img = bytearray(wire.frame_bytes(frame))
        img[100] ^= 0x04
        assert wire.crc_of(bytes(img)) != documented[name]


def test_config_hash_reference_vectors_of_the_page() -> None:
    text = DOC.read_text()
    rows = re.findall(r"^\| `configs/robots/(\w+\.toml)` \| `([0-9a-f]{16})` \|$", text, re.M)
    assert len(rows) >= 2
    for file, hex_ in rows:
        assert wire.hash_hex(wire.config_hash(ROBOTS / file)) == hex_, file


def test_config_hash_equals_the_rust_binary_for_every_robot(guard_bin: Path) -> None:
    files = sorted(ROBOTS.glob("*.toml"))
    assert len(files) >= 8
    for f in files:
        doc = wire.load_robot(f)
        pose = ",".join(str(float(x)) for x in doc["home_pose"])
        out = subprocess.run(
            [str(guard_bin), "pose", "--robot", str(f), "--pose", pose],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        m = re.search(r"config hash ([0-9a-f]{16})", out)
        assert m is not None, out
        assert wire.hash_hex(wire.config_hash(f)) == m.group(1), f.name


def test_config_hash_of_an_edited_file_equals_the_rust_binary(
    guard_bin: Path, tmp_path: Path
) -> None:
    """Unnamed cables (`cable<i>`), integer spelling, -0.0 and a changed value: the Python
    canonical form follows the Rust one on each (and the value change moves the hash)."""
    base = STADIUM.read_text()
    edits = {
        "unnamed": "\n".join(
            line for line in base.splitlines() if not line.startswith('name = "A')
        ),
        "integer": base.replace("mass_kg = 30.0", "mass_kg = 30"),
        "negzero": base.replace("gravity_in_world_m_s2 = [0.0,", "gravity_in_world_m_s2 = [-0.0,"),
        "heavier": base.replace("mass_kg = 30.0", "mass_kg = 30.5"),
    }
    hashes = {}
    for tag, text in edits.items():
        assert text != base, tag
        f = tmp_path / f"{tag}.toml"
        f.write_text(text)
        out = subprocess.run(
            [str(guard_bin), "pose", "--robot", str(f), "--pose", "60,-40,-15"],
            capture_output=True, text=True, check=True,
        ).stdout
        m = re.search(r"config hash ([0-9a-f]{16})", out)
        assert m is not None, out
        hashes[tag] = wire.hash_hex(wire.config_hash(f))
        assert hashes[tag] == m.group(1), tag
    stadium = wire.hash_hex(wire.config_hash(STADIUM))
    assert hashes["integer"] == hashes["negzero"] == stadium
    assert hashes["unnamed"] != stadium and hashes["heavier"] != stadium


# --- the drive against the daemon --------------------------------------------------------


class Procs:
    """Child processes of one run, stopped (SIGTERM, then SIGKILL) by their handles."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[str]] = []

    def start(self, args: list[str], log: Path) -> subprocess.Popen[str]:
        f = open(log, "w")  # noqa: SIM115 - closed with the process
        p = subprocess.Popen(args, cwd=REPO, stdout=f, stderr=subprocess.STDOUT, text=True)
        self.procs.append(p)
        return p

    def stop_all(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def wait_created(instance: str, proc: subprocess.Popen[str], log: Path) -> None:
    """Waits until `proc` has opened (here: created) all five services of `instance`: the
    command event is the last one both sides open."""
    import iceoryx2 as iox2

    name = iox2.ServiceName.new(f"cdpr-guard/{instance}/commands/event")
    deadline = time.monotonic() + 30.0
    while not iox2.Service.does_exist(
        name, iox2.config.default(), iox2.MessagingPattern.Event, iox2.ServiceType.Ipc
    ):
        assert proc.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "services not created in 30 s"
        time.sleep(0.02)


def wait_ready(ready: Path, proc: subprocess.Popen[str], log: Path) -> None:
    """Waits for the drive's `--ready-file` (its clock starts then)."""
    deadline = time.monotonic() + 30.0
    while not ready.exists():
        assert proc.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "drive not ready in 30 s"
        time.sleep(0.01)


def _py(module: str, *args: str) -> list[str]:
    return [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(EXAMPLES)!r}); "
            f"from cdpr_drive.{module} import main; raise SystemExit(main(sys.argv[1:]))",
            *args]


def run_pair(
    guard_bin: Path, tmp: Path, order: str, fault: str
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any], str]:
    """Runs guard, observer and drive; returns (drive report, observer report, guard
    summary, guard log)."""
    instance = f"pydrive{os.getpid()}{order[0]}{fault[0]}{tmp.name}"
    mcap = tmp / "run.mcap"
    drive_s, fault_at = 5.0, 2.5
    drive_args = _py(
        "drive",
        "--robot", str(STADIUM), "--instance", instance, "--duration", str(drive_s),
        "--report", str(tmp / "drive.json"), "--rt-priority", str(DRIVE_RT_PRIORITY),
    )
    drive_args += (
        # a flight (11.4 m in 2 s, rest to rest) before the stall; a hold before the exit
        ["--move-by", ",".join(map(str, FLIGHT_M)), "--move-at", "0.3", "--move-s", "2.0",
         "--stall-at", str(fault_at), "--stall-s", "1.0"]
        if fault == "stall"
        else ["--exit-at", str(fault_at)]
    )
    guard_args = [
        str(guard_bin), "run", "--robot", str(STADIUM), "--instance", instance, "--arm",
        "--duration-s", str(drive_s + 3.0), "--mcap", str(mcap),
    ]
    observer_args = _py(
        "observe", "--robot", str(STADIUM), "--instance", instance,
        "--duration", str(drive_s + 3.5), "--report", str(tmp / "observer.json"),
    )
    procs = Procs()
    try:
        # the first process creates the services (checked), then the observer, the other
        if order == "guard_first":
            guard = procs.start(guard_args, tmp / "guard.log")
            wait_created(instance, guard, tmp / "guard.log")
            observer = procs.start(observer_args, tmp / "observer.log")
            time.sleep(0.5)
            drive = procs.start(drive_args, tmp / "drive.log")
        else:
            drive = procs.start(drive_args, tmp / "drive.log")
            wait_created(instance, drive, tmp / "drive.log")
            observer = procs.start(observer_args, tmp / "observer.log")
            time.sleep(0.3)
            guard = procs.start(guard_args, tmp / "guard.log")
        assert drive.wait(timeout=60) == 0, (tmp / "drive.log").read_text()
        assert guard.wait(timeout=60) == 0, (tmp / "guard.log").read_text()
        assert observer.wait(timeout=60) == 0, (tmp / "observer.log").read_text()
    finally:
        procs.stop_all()
    guard_log = (tmp / "guard.log").read_text()
    summary = json.loads(
        subprocess.run(
            [str(guard_bin), "inspect", str(mcap)], capture_output=True, text=True, check=True
        ).stdout
    )
    return (
        json.loads((tmp / "drive.json").read_text()),
        json.loads((tmp / "observer.json").read_text()),
        summary,
        guard_log,
    )


def rises(obs: dict[str, Any], bit: int, after_ns: int, before_ns: int | None) -> bool:
    """`True` when alarm `bit` went from clear to set between the two guard times."""
    prev = 0
    for t, flags in obs["alarm_changes"]:
        if not prev & bit and flags & bit and t > after_ns and (before_ns is None or t < before_ns):
            return True
        prev = flags
    return False


@pytest.mark.parametrize("fault", ["stall", "exit"])
@pytest.mark.parametrize("order", ["guard_first", "drive_first"])
def test_python_drive_against_the_daemon(
    guard_bin: Path, tmp_path: Path, order: str, fault: str
) -> None:
    for attempt in range(ATTEMPTS):
        tmp = tmp_path / f"attempt{attempt}"
        tmp.mkdir()
        drive, obs, summary, guard_log = run_pair(guard_bin, tmp, order, fault)
        if not starved(drive):
            break
    else:
        pytest.fail(f"host starved the drive in {ATTEMPTS} attempts: {drive['max_publish_gap_ns']} ns")
    assert "Error" not in guard_log and "failed" not in guard_log, guard_log
    assert drive["config_hash"] == wire.hash_hex(wire.config_hash(STADIUM))

    # the guard accepted samples and armed before the fault
    fault_ns = drive["stall_start_mono_ns"] if fault == "stall" else drive["exit_mono_ns"]
    assert fault_ns is not None
    assert "monitor" in obs["mode_first_mono_ns"], obs["modes_in_order"]
    assert obs["mode_first_mono_ns"]["monitor"] < fault_ns
    assert summary["counters"]["invalid_samples"] == 0, summary
    assert summary["robot"] == "stadium_camera"
    # the plant's dynamics agree with the guard's model: no break seen in flight or hold
    assert obs["detected_cable"] is None and summary["detected_cable"] is None

    # every command CRC-valid and for this robot; the counted ones answer a recent sample
    assert drive["commands_received"] > 100
    assert drive["commands_invalid"] == 0, drive["commands_invalid_reasons"]
    assert obs["command_frames"] > 100 and obs["command_crc_errors"] == 0
    assert obs["status_frames"] > 100 and obs["status_crc_errors"] == 0
    assert drive["commands_counted"] > 100
    assert drive["commands_stale"] == 0
    assert 0 <= drive["max_answer_lag_samples"] <= 50
    # n_cables of the status is the robot's in every mode seen (the page's check_robot)
    assert set(obs["status_n_cables"]) == {"4"}, obs["status_n_cables"]

    safe_ns = obs["mode_first_mono_ns"].get("safe_stop")
    assert safe_ns is not None, obs["modes_in_order"]
    assert safe_ns > fault_ns
    assert summary["final_mode"] == "SafeStop"
    if fault == "stall":
        end_ns = drive["stall_end_mono_ns"]
        # the watchdog fired while the drive was still frozen
        assert safe_ns < end_ns
        # the stale-samples alarm rose during the stall
        assert rises(obs, wire.ALARM_STALE_SAMPLES, fault_ns, end_ns), obs["alarm_changes"]
        # commands on ticks without a sample repeat the last answered seq
        during = [c for c in obs["commands"] if fault_ns + 20_000_000 < c[0] < end_ns]
        assert len(during) >= 10
        answered = {c[1] for c in during}
        assert len(answered) == 1, answered
        assert 0 <= drive["stall_last_seq"] - answered.pop() <= 50
        assert any(c[2] == wire.CMD_SAFE_STOP for c in during)
        # the drive read the SafeStop when it resumed and stopped locally
        assert drive["local_stop_reason"] == "safe_stop_command"
        assert drive["local_stop_mono_ns"] >= end_ns
        assert drive["final_state"] == "local_stop"
        # the flight arrived before the stall; the brakes held the platform there
        home = wire.load_robot(STADIUM)["home_pose"]
        target = [h + d for h, d in zip(home, FLIGHT_M)]
        assert max(abs(p - t) for p, t in zip(drive["final_position_m"], target)) < 0.01
    else:
        assert rises(obs, wire.ALARM_DRIVE_DEAD, fault_ns, None), obs["alarm_changes"]
        # no sample after the exit: the guard's commands keep answering the last one
        after = [c for c in obs["commands"] if c[0] > fault_ns + 50_000_000]
        answered = {c[1] for c in after}
        assert len(answered) == 1, answered
        assert 0 <= drive["exit_last_seq"] - answered.pop() <= 50


CUT_AT_S, KILL_AFTER_S = 1.5, 1.5


def run_cut(guard_bin: Path, tmp: Path, instance: str, robot: Path, cable: int) -> None:
    """Guard, observer and a drive on `robot` that loses `cable`; the guard is SIGKILLed
    `KILL_AFTER_S` after the cut."""
    procs = Procs()
    try:
        guard = procs.start(
            [str(guard_bin), "run", "--robot", str(robot), "--instance", instance, "--arm",
             "--duration-s", "20"],
            tmp / "guard.log",
        )
        wait_created(instance, guard, tmp / "guard.log")
        observer = procs.start(
            _py("observe", "--robot", str(robot), "--instance", instance,
                "--duration", "5.5", "--report", str(tmp / "observer.json")),
            tmp / "observer.log",
        )
        time.sleep(0.3)
        drive = procs.start(
            _py("drive", "--robot", str(robot), "--instance", instance, "--duration", "5",
                "--cut-at", str(CUT_AT_S), "--cut-cable", str(cable),
                "--report", str(tmp / "drive.json"),
                "--rt-priority", str(DRIVE_RT_PRIORITY), "--ready-file", str(tmp / "ready")),
            tmp / "drive.log",
        )
        wait_ready(tmp / "ready", drive, tmp / "drive.log")
        time.sleep(CUT_AT_S + KILL_AFTER_S)
        assert guard.poll() is None, (tmp / "guard.log").read_text()
        guard.kill()  # SIGKILL, by its handle
        guard.wait()
        assert drive.wait(timeout=60) == 0, (tmp / "drive.log").read_text()
        assert observer.wait(timeout=60) == 0, (tmp / "observer.log").read_text()
    finally:
        procs.stop_all()


@pytest.mark.parametrize(
    ("robot", "cable"),
    [("stadium_camera", 3), ("planar_square_4", 0)],  # ellipse, linear recovery
)
def test_python_drive_follows_a_recovery_and_stops_on_t_cmd_when_the_guard_dies(
    guard_bin: Path, tmp_path: Path, robot: str, cable: int
) -> None:
    """A cable cut on the Python plant: the guard detects it, names it, commands the
    recovery and the drive applies its torques (`FollowingGuard`); SIGKILL of the guard
    while the drive follows it: no command any more, the drive stops by its own `T_cmd`
    watchdog."""
    for attempt in range(ATTEMPTS):
        tmp = tmp_path / f"attempt{attempt}"
        tmp.mkdir()
        run_cut(guard_bin, tmp, f"pydrive{os.getpid()}cut{robot[:3]}{attempt}",
                ROBOTS / f"{robot}.toml", cable)
        d = json.loads((tmp / "drive.json").read_text())
        if not starved(d):
            break
    else:
        pytest.fail(f"host starved the drive in {ATTEMPTS} attempts: {d['max_publish_gap_ns']} ns")
    obs = json.loads((tmp / "observer.json").read_text())
    assert d["commands_invalid"] == 0 and d["commands_stale"] == 0
    # the guard named the cut cable after the cut and flew a recovery
    assert obs["detected_cable"] == cable
    assert obs["detected_mono_ns"] > d["cut_mono_ns"]
    # (the observer may connect after the guard armed: `disarmed` need not be seen)
    modes = [m for m in obs["modes_in_order"] if m != "disarmed"]
    assert modes[:2] == ["monitor", "recovery"], obs["modes_in_order"]
    assert d["command_modes"].get("recovery", 0) > 100
    states = [s["state"] for s in d["states"]]
    assert states == ["nominal", "following_guard", "local_stop"], d["states"]
    following_ns = d["states"][1]["t_mono_ns"]
    assert following_ns > d["cut_mono_ns"]
    # the guard died while the drive followed it: the drive's own watchdog stopped it
    assert d["local_stop_reason"] == "command_timeout"
    assert d["local_stop_mono_ns"] > following_ns


def test_a_drive_first_without_the_event_settings_stops_the_guard(
    guard_bin: Path, tmp_path: Path
) -> None:
    """What the page said before: counts only, no notifier event ids. Created first by a
    drive, the guard cannot open the event service (iceoryx2 compares the ids it sets)."""
    import iceoryx2 as iox2

    from cdpr_drive import services

    instance = f"pydrive{os.getpid()}old"
    h = wire.config_hash(STADIUM)
    node = services.create_node("old-page-drive")
    names = services.names(instance)
    old_event = (
        node.service_builder(iox2.ServiceName.new(names["sample_event"]))
        .event()
        .max_notifiers(services.EVENT_MAX_NOTIFIERS)
        .max_listeners(services.EVENT_MAX_LISTENERS)
        .max_nodes(services.EVENT_MAX_NODES)
        .event_id_max_value(services.EVENT_ID_MAX_VALUE)
        .open_or_create_with_attributes(services.verifier(h))
    )
    out = subprocess.run(
        [str(guard_bin), "run", "--robot", str(STADIUM), "--instance", instance, "--arm",
         "--duration-s", "2"],
        capture_output=True, text=True, timeout=60,
    )
    assert out.returncode != 0
    assert "IncompatibleNotifierDroppedEvent" in out.stderr + out.stdout, out.stderr
    del old_event
    # the page's settings (services.open_event) on a fresh instance: the guard runs
    instance = f"pydrive{os.getpid()}new"
    ok_event = services.open_event(node, services.names(instance)["sample_event"], h)
    out = subprocess.run(
        [str(guard_bin), "run", "--robot", str(STADIUM), "--instance", instance, "--arm",
         "--duration-s", "0.5"],
        capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 0, out.stderr
    del ok_event
