//! Replay of a 6-DOF run recorded with offline hold-pose tables (issue 15: "replay bit for
//! bit"; the daemon's `--hold-tables`).
//!
//! The daemon's own start-up path builds the core: `setup::load_with_hold_tables` with a
//! folder holding a residual table (facet-walk WEC, `wec_zonotope::residual_table`) for the
//! cable the scenario cuts, and the run metadata of `setup::meta_for` plus
//! `setup::note_hold_tables`. The shipped `ipanema_2_rotate_cut` flight (translating and
//! rotating, cable 0 cut mid-segment) runs in lockstep against `cdpr_drive_sim::DriveSim`
//! (wire frames both ways) and every cycle goes through the real recorder into an MCAP file.
//! Asserted: the replay (`replay::replay_log`, the tuning and the table folder taken from the
//! log's metadata) repeats every cycle bit for bit on every compared channel, with the break
//! and the plan in it; with a stale table in the folder (the table of another robot under the
//! same file name) the replay is refused as `GuardError::HoldTable`; with the folder gone it
//! is refused as `GuardError::Config`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::GuardError;
use cdpr_guard::record::CycleRecord;
use cdpr_guard::recorder::RecorderHandle;
use cdpr_guard::replay::{META_HOLD_TABLES_DIR, replay_log};
use cdpr_guard::setup::{load_with_hold_tables, meta_for, note_hold_tables};
use cdpr_wire::{EncoderSample, TensionCommand};
use supervisor::{CycleInput, CycleOutput, OperatorRequest, PlanKind};
use wec_zonotope::residual_table::{
    ResidualTable, ResidualTableSettings, residual_table_file_name,
};

fn config(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs")
        .join(rel)
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "cdpr-guard-replay-rigid-{tag}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_6dof_run_with_hold_tables_replays_bit_for_bit_and_needs_the_same_tables() {
    // the recording core and the replay's fresh one side by side exceed a test thread's
    // default stack (a rigid-body core is some 300 kB)
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(run)
        .unwrap()
        .join()
        .unwrap();
}

fn run() {
    let robot_path = config("robots/ipanema_2.toml");
    let sc = Scenario::from_toml_path(config("scenarios/ipanema_2_rotate_cut.toml")).unwrap();
    let (cable, cut_s) = sc.first_cut().unwrap();
    let model0 = cdpr_model::Robot::from_toml_path(&robot_path).unwrap();
    let settings = ResidualTableSettings {
        step_m: 0.2,
        tilts_rad: vec![],
        tension_margin_n: 4.0,
    };
    let table = ResidualTable::build(&model0, cable, &settings, &|_, _| {}).unwrap();
    assert!(
        table.best().is_some(),
        "the table of cable {cable} holds no pose"
    );
    let tables = out_dir("tables");
    let table_path = tables.join(residual_table_file_name(cable));
    table.save(&table_path).unwrap();

    // the daemon's start-up: core with the tables, run metadata noting them
    let (model, mut sup, rep) = load_with_hold_tables(&robot_path, Some(&tables)).unwrap();
    assert!(
        rep.loaded.iter().any(|(c, n, _)| *c == cable && *n > 0),
        "table of cable {cable} not loaded: {rep:?}"
    );
    let mut meta = meta_for(&model, &robot_path);
    note_hold_tables(&mut meta, &rep);
    assert_eq!(
        meta.entries.get(META_HOLD_TABLES_DIR),
        Some(&tables.display().to_string())
    );

    // the flight: the cut plus 3 s of braking and hold
    let mut sc = sc;
    sc.duration_s = cut_s + 3.0;
    let logs = out_dir("log");
    let path = logs.join("run.mcap");
    let mut rec = RecorderHandle::start(&path, 1 << 16, &meta).unwrap();
    let mut sim = DriveSim::new(&model, &sc, sc.seed).unwrap();
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut k = 0u64;
    let (mut breaks, mut plan) = (0u64, PlanKind::None);
    loop {
        let r = sim.step(cmd.as_ref(), &mut frame);
        let (s, chk) = cdpr_guard::wire::decode_sample(&frame);
        let mut input = if r.publish == Publish::Skip {
            CycleInput::EMPTY
        } else {
            CycleInput::with_sample(s)
        };
        if let Some((_, c)) = input.sample.as_mut() {
            *c = chk;
        }
        if k == 10 {
            input.request = OperatorRequest::Arm;
        }
        let now = (r.t_s * 1e9) as u64 + 200_000;
        sup.step(&input, now, &mut out);
        breaks += u64::from(out.events.break_detected.is_some());
        if out.events.plan_selected && plan == PlanKind::None {
            plan = out.status.plan_kind;
        }
        assert!(rec.push(&CycleRecord {
            now_ns: now,
            input,
            output: out,
        }));
        cmd = Some(cdpr_guard::wire::encode_command(
            &out.command,
            1,
            k + 1,
            now,
            model.config_hash(),
        ));
        k += 1;
        if r.done {
            break;
        }
    }
    assert_eq!(rec.drops(), 0);
    assert_eq!(rec.finish().unwrap(), k);
    assert!(breaks >= 1, "the scenario's cut was not declared");
    assert_eq!(plan, PlanKind::RigidBrake, "the rigid branch under test");

    // the replay rebuilds the core with the recorded tuning and the same tables
    let rp = replay_log(&path, &model).unwrap();
    assert!(
        rp.is_exact() && rp.cycles as u64 == k && rp.breaks >= 1 && rp.plans >= 1,
        "replay with the run's tables: {} mismatched of {} (of {k} recorded), contiguous {}, \
         drops {}, breaks {}, plans {}, first {:?}",
        rp.mismatched_cycles,
        rp.cycles,
        rp.contiguous,
        rp.recorder_drops,
        rp.breaks,
        rp.plans,
        rp.first_mismatch
    );
    println!(
        "{k} cycles recorded with the table of cable {cable} ({} poses, best margin {:.1} N): \
         replayed bit for bit, {} breaks, {} plans",
        table.entries.len(),
        table.best().map_or(f64::NAN, |e| e.margin_n),
        rp.breaks,
        rp.plans
    );

    // a stale table in the folder (another robot's, same file name): refused, typed
    let other = cdpr_model::Robot::from_toml_path(config("robots/ipanema_8.toml")).unwrap();
    let stale = ResidualTable::build(&other, cable, &settings, &|_, _| {}).unwrap();
    stale.save(&table_path).unwrap();
    let e = replay_log(&path, &model).unwrap_err();
    assert!(
        matches!(e, GuardError::HoldTable(_)),
        "replay with a stale table: {e}"
    );
    // the folder gone: refused, typed
    std::fs::remove_dir_all(&tables).unwrap();
    let e = replay_log(&path, &model).unwrap_err();
    assert!(
        matches!(e, GuardError::Config { .. }) && e.to_string().contains("hold"),
        "replay without the run's tables: {e}"
    );
    std::fs::remove_dir_all(&logs).ok();
}
