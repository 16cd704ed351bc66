//! Fuzz target `sample_step`: arbitrary bytes -> a sequence of `EncoderSample` wire frames ->
//! `cdpr_wire` decode + validate -> `cdpr_guard::wire::decode_sample` -> one
//! `Supervisor::step` per frame, starting from a fresh core for a shipped robot.
//!
//! Input layout: byte 0 picks the robot (bit 7) and the repairs applied to every frame
//! (bit 0: header version/kind/config hash/cable count/drive state made plausible,
//! bit 1: CRC re-sealed), so the fuzzer reaches the core's content checks and the mode
//! machine, not only the CRC check. Then per cycle: one control byte (bits 0-1 operator
//! request, bit 2 no sample this cycle, bit 3 drive reported dead, bits 4-7 extra cycle
//! periods of time) followed by up to 440 frame bytes (zero padded).
//!
//! Must never panic; every command must be finite with tensions in [0, tension_max_n].
#![no_main]

use std::sync::OnceLock;

use cdpr_wire::{EncoderSample, Frame, FrameKind, WIRE_VERSION};
use libfuzzer_sys::fuzz_target;
use supervisor::{
    CycleInput, CycleOutput, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

const ROBOTS: [&str; 2] = [
    include_str!("../../../../configs/robots/prototype_2dof.toml"),
    include_str!("../../../../configs/robots/spatial_cube_4.toml"),
];
const MAX_CYCLES: usize = 64;
const PERIOD_NS: u64 = 1_000_000;

fn template(i: usize) -> &'static Supervisor {
    static CORES: [OnceLock<Supervisor>; 2] = [OnceLock::new(), OnceLock::new()];
    CORES[i].get_or_init(|| {
        let robot = cdpr_model::Robot::from_toml_str(ROBOTS[i], "fuzz").expect("shipped robot");
        let (_, safe) = supervisor::model::params_from_robot(&robot).expect("params");
        Supervisor::new(
            &robot,
            SupervisorConfig::default(),
            &safe,
            RecoveryPlanners::from_robot(&robot),
        )
        .expect("supervisor")
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&ctl, mut rest)) = data.split_first() else {
        return;
    };
    let mut sup = template(usize::from(ctl >> 7)).clone();
    let robot = *sup.robot();
    let n = robot.n_cables;
    let mut out = CycleOutput::default();
    let mut now_ns = 1_000_000_000u64;
    for _ in 0..MAX_CYCLES {
        let Some((&op, tail)) = rest.split_first() else {
            break;
        };
        let take = tail.len().min(EncoderSample::WIRE_SIZE);
        let mut bytes = [0u8; EncoderSample::WIRE_SIZE];
        bytes[..take].copy_from_slice(&tail[..take]);
        rest = &tail[take..];

        // The strict decoder must not panic on any image.
        let _ = EncoderSample::from_bytes(&bytes);
        let _ = EncoderSample::from_bytes(&tail[..take]);
        let mut f = EncoderSample::read_fields(&bytes);
        if ctl & 1 != 0 {
            f.header.version = WIRE_VERSION;
            f.header.kind = FrameKind::EncoderSample as u16;
            f.header.config_hash = robot.config_hash;
            f.n_cables = n as u32;
            f.drive_state = 1 + f.drive_state % 3;
        }
        if ctl & 2 != 0 {
            f.seal();
        }
        let _ = f.validate();
        let _ = f.check_robot(robot.config_hash, n);
        let decoded = cdpr_guard::wire::decode_sample(&f);

        let request = match op & 3 {
            0 => OperatorRequest::None,
            1 => OperatorRequest::Arm,
            2 => OperatorRequest::Rearm,
            _ => OperatorRequest::Disarm,
        };
        let input = CycleInput {
            sample: if op & 4 == 0 { Some(decoded) } else { None },
            request,
            drive_alive: op & 8 == 0,
        };
        now_ns += PERIOD_NS * (1 + u64::from(op >> 4));
        let _status = sup.step(&input, now_ns, &mut out);

        let c = &out.command;
        assert!(c.n_cables <= supervisor::MAX_CABLES);
        for i in 0..n {
            let t = c.tension_n[i];
            let tmax = robot.cables[i].tension_max_n;
            assert!(
                t.is_finite() && c.torque_nm[i].is_finite(),
                "non-finite command {c:?}"
            );
            assert!(
                t >= 0.0 && t <= tmax * (1.0 + 1e-9),
                "tension {t} N of cable {i} outside [0, {tmax}]"
            );
        }
    }
});
