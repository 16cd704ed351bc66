//! recovery-linear benches: the connecting-path LP (exact = cdpr-model's
//! bounded simplex, vs clarabel on the same LP), the full per-cycle step in the connecting-path and straight-line
//! phases, for the 2x4 (planar_square_4_ch4), 3x4 (spatial_cube_4) and 6x8
//! (ipanema_8) robots. Seeded states, real configs.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use cdpr_model::Robot;
use cdpr_model::lp::BoundedSimplex;
use cdpr_model::sim::{SimParams, Simulator};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use recovery_linear::reference::clarabel_solve;
use recovery_linear::{
    ConnectingPathMethod, LandingStatus, LinearRecovery, Phase, PlatformState, RecoverySettings,
    ScenarioAnalyzer, SectorTable,
};
use std::hint::black_box;
use std::time::Duration;

fn robot(name: &str) -> Robot {
    Robot::from_toml_path(format!(
        "{}/configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

struct Case {
    label: &'static str,
    robot: Robot,
    broken: usize,
    cp_state: PlatformState,
    sl_state: PlatformState,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            label: "2x4",
            robot: robot("planar_square_4_ch4"),
            broken: 1,
            cp_state: PlatformState::from_slices(&[0.378, 0.125], &[0.694, -0.251]).unwrap(),
            sl_state: PlatformState::from_slices(&[0.2, 0.1], &[-0.4, -0.3]).unwrap(),
        },
        Case {
            label: "3x4",
            robot: robot("spatial_cube_4"),
            broken: 3,
            cp_state: PlatformState::from_slices(&[1.18, -0.92, -1.16], &[1.3, -0.2, -1.1])
                .unwrap(),
            sl_state: PlatformState::from_slices(&[0.8, -0.6, -1.2], &[-0.3, 0.15, 0.02]).unwrap(),
        },
        Case {
            label: "6x8",
            robot: robot("ipanema_8"),
            broken: 0,
            cp_state: PlatformState::from_slices(
                &[0.3, 0.2, 1.4, 0.02, -0.01, 0.03],
                &[0.5, -0.4, 0.1, 0.05, 0.0, -0.05],
            )
            .unwrap(),
            sl_state: PlatformState::from_slices(
                &[0.3, 0.2, 1.4, 0.0, 0.0, 0.0],
                &[-0.2, -0.1, 0.05, 0.0, 0.0, 0.0],
            )
            .unwrap(),
        },
    ]
}

fn settings(r: &Robot, idx: usize) -> RecoverySettings {
    let sp = r.safe_points()[idx.min(r.safe_points().len() - 1)].position_in_world;
    RecoverySettings::new([sp.x, sp.y, sp.z])
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("linear");
    g.measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    for case in cases() {
        let sp_idx = if case.label == "2x4" { case.broken } else { 0 };
        let s = settings(&case.robot, sp_idx);
        let mut planner = LinearRecovery::new(&case.robot, &[case.broken], s).unwrap();
        let lp = planner.connecting_path_lp(&case.cp_state).unwrap();
        let exact = lp.solve().unwrap();
        let reference = clarabel_solve(&lp).unwrap();
        eprintln!(
            "{}: CP LP n = {}, k_eq = {}, status {:?} / clarabel {:?}, objective {:.6} / {:.6}",
            case.label,
            lp.n,
            lp.k_eq,
            exact.status,
            reference.status,
            exact.objective,
            reference.objective
        );
        let mut engine = BoundedSimplex::new();
        g.bench_function(format!("cp_lp_exact/{}", case.label), |b| {
            b.iter(|| black_box(black_box(&lp).solve_with(&mut engine).unwrap()))
        });
        g.bench_function(format!("cp_lp_clarabel/{}", case.label), |b| {
            b.iter(|| black_box(clarabel_solve(black_box(&lp))))
        });
        let mut tau = vec![0.0; case.robot.n_cables()];
        // full per-cycle step, connecting-path phase (mode persists for a fixed CP state)
        let mut cp = LinearRecovery::new(
            &case.robot,
            &[case.broken],
            RecoverySettings {
                brake_first_if_possible: false,
                ..s
            },
        )
        .unwrap();
        let ph = cp.step(&case.cp_state, &mut tau).unwrap();
        eprintln!("{}: step at the CP state -> {ph:?}", case.label);
        g.bench_function(format!("step_connecting_path/{}", case.label), |b| {
            b.iter(|| black_box(cp.step(black_box(&case.cp_state), &mut tau).unwrap()))
        });
        // full per-cycle step, straight-line phase (a state already aligned with the safe point)
        let mut sl_state = case.sl_state;
        let nf = if case.robot.motion().is_planar() {
            2
        } else {
            3
        };
        let d: Vec<f64> = (0..nf)
            .map(|k| s.safe_point_in_world_m[k] - sl_state.pose[k])
            .collect();
        let dn = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        for (twist_k, d_k) in sl_state.twist.iter_mut().zip(&d) {
            *twist_k = 0.3 * d_k / dn;
        }
        let mut sl = LinearRecovery::new(&case.robot, &[case.broken], s).unwrap();
        let ph = sl.step(&sl_state, &mut tau).unwrap();
        eprintln!("{}: step at the SL state -> {ph:?}", case.label);
        assert!(matches!(
            ph,
            Phase::StraightLine | Phase::ConnectingPath | Phase::Infeasible
        ));
        g.bench_function(format!("step_straight_line/{}", case.label), |b| {
            b.iter(|| black_box(sl.step(black_box(&sl_state), &mut tau).unwrap()))
        });
    }
    landing_benches(&mut g);
    g.finish();
}

/// Snapshots of a planner with a sector table (n = dof suspended robots) before the cycle
/// of the landing search (static check, the law planned, the hold's tensions) and in the
/// landing law, taken from a closed loop on cdpr-model's simulator
/// (ideal tension sources), with the state of the next cycle.
fn landing_snapshots(
    name: &str,
    broken: usize,
    x0: &[f64],
    v0: &[f64],
) -> [(LinearRecovery, PlatformState); 2] {
    let r = robot(name);
    let planar = r.motion().is_planar();
    let mut an = ScenarioAnalyzer::new(&r, &[broken], None).unwrap();
    let sp = an
        .safe_point_with_clearance(if planar { 15 } else { 7 }, 0.2)
        .unwrap()
        .position_in_world_m;
    let mut s = RecoverySettings::new(sp);
    if planar {
        s.method = ConnectingPathMethod::QuadrantRule { v_max_m_s: 1.5 };
        s.radial_force_max_n = Some(5.0);
    }
    let table = if planar {
        SectorTable::compute(&r, &[broken], &s, 72, 1, 0.01).unwrap()
    } else {
        SectorTable::compute(&r, &[broken], &s, 24, 1, 0.025).unwrap()
    };
    let mut planner = LinearRecovery::new(&r, &[broken], s).unwrap();
    planner.attach_sector_table(table).unwrap();
    let (dof, m) = (r.dof(), r.n_cables());
    let mut sim = Simulator::new(&r, x0, v0, &vec![1.0; m], SimParams::default()).unwrap();
    sim.cut_cable(broken).unwrap();
    let (mut x, mut v, mut tau) = (vec![0.0; dof], vec![0.0; dof], vec![0.0; m]);
    let (mut start, mut flying) = (None, None);
    for _ in 0..20_000 {
        sim.pose(&mut x).unwrap();
        sim.twist(&mut v).unwrap();
        let st = PlatformState::from_slices(&x, &v).unwrap();
        if start.is_some() {
            flying = Some((planner.clone(), st));
            break;
        }
        let before = planner.clone();
        planner.step(&st, &mut tau).unwrap();
        if matches!(planner.report().landing, LandingStatus::Flying { .. }) {
            // the cycle of the landing search: the law planned in one pass over the table,
            // holding meanwhile (the law starts the next cycle)
            start = Some((before, st));
        }
        sim.set_ideal_tensions(Some(&tau)).unwrap();
        sim.run_steps(10);
    }
    [start.unwrap(), flying.unwrap()]
}

/// The per-cycle step with landing: the cycle of the landing search (static check, the
/// search's first target, i.e. the law planned in one pass over the table, the hold's
/// tensions) and one cycle of the landing law (`Flying`); the planner is cloned per iteration outside the
/// timing, and dropped outside it too (the law advances every step); one clone per
/// iteration (`PerIteration`), so the step runs on a freshly written, cache-warm copy.
fn landing_benches(g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    for (label, name, broken, x0, v0) in [
        (
            "2x3",
            "prototype_2dof",
            2,
            vec![0.55, 0.55],
            vec![0.45, -0.25],
        ),
        (
            "3x4",
            "spatial_cube_4",
            3,
            vec![1.18, -0.92, -1.16],
            vec![0.3, -0.1, -0.2],
        ),
    ] {
        let m = robot(name).n_cables();
        let [start, flying] = landing_snapshots(name, broken, &x0, &v0);
        for (phase, (pl, st)) in [("landing_search", start), ("landing_law", flying)] {
            let mut tau = vec![0.0; m];
            g.bench_function(format!("step_{phase}/{label}"), |b| {
                b.iter_batched_ref(
                    || pl.clone(),
                    |p| black_box(p.step(black_box(&st), &mut tau).unwrap()),
                    BatchSize::PerIteration,
                )
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
