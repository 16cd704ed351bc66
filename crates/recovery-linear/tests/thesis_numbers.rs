//! The thesis's 4.2.4 (Table 2) and 4.3.3 (safe point z = -1.169 m) numbers,
//! recomputed and printed side by side; what must hold physically is asserted
//! (bang-bang connecting path with the 7.5 N cap, local optimality of the safe
//! point, the law inside the bounds, the bounds conservative against the WEC).
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod common;

use common::{Plant, config};
use recovery_linear::{
    LawStatus, LinearRecovery, Phase, PlatformState, RecoveryError, RecoverySettings,
    ScenarioAnalyzer, SectorTable, plan_straight_law,
};

const S3: f64 = 0.577_350_269_189_625_8; // sqrt(3)/3

#[test]
fn table_2_planar_connecting_path_and_offline_law() {
    let robot = config("planar_square_4_ch4");
    let broken = [1usize]; // A2 = (1, 1): the thesis's vertex B; residual SEW = triangle A1-A3-A4
    let sp = [-S3, -S3, 0.0];
    let mut settings = RecoverySettings::new(sp);
    settings.tension_max_after_failure_n = Some(7.5);
    settings.brake_first_if_possible = false; // chapter-4 flow: connecting path first
    let mut planner = LinearRecovery::new(&robot, &broken, settings).unwrap();
    // Table 2 at t_f: x = 0.378, y = 0.125, v_r = -0.411, v_t = -0.613. The thesis's t axis is r
    // turned by -90 deg: with it the LP optimum is the pattern the thesis reports (vertex A at
    // tau_max, C and D at tau_min); with +90 deg it is A3 and A4 at tau_max (a different motion).
    let p0 = [0.378, 0.125];
    let d = [sp[0] - p0[0], sp[1] - p0[1]];
    let dist = d[0].hypot(d[1]);
    let r = [d[0] / dist, d[1] / dist];
    let t = [r[1], -r[0]];
    let v0 = [-0.411 * r[0] - 0.613 * t[0], -0.411 * r[1] - 0.613 * t[1]];
    let plant = Plant::new(&robot, &broken);
    let (mut x, mut v) = ([p0[0], p0[1], 0.0], [v0[0], v0[1], 0.0]);
    let mut tau = [0.0; 4];
    let mut cp_end = None;
    let mut saturated_pattern = true;
    let (mut at_max, mut at_min) = ([0usize; 4], [0usize; 4]);
    let mut time = 0.0;
    for _ in 0..20_000 {
        let st = PlatformState::from_slices(&x[..2], &v[..2]).unwrap();
        let ph = planner.step(&st, &mut tau).unwrap();
        if ph == Phase::ConnectingPath && cp_end.is_none() {
            for i in 0..4 {
                if tau[i] >= 7.5 - 1e-9 {
                    at_max[i] += 1;
                }
                if i != 1 && tau[i] <= 0.5 + 1e-9 {
                    at_min[i] += 1;
                }
            }
            // LP (4.2) optimum is a vertex: with 3 cables and one constraint, at most one cable strictly inside
            let inner = [0, 2, 3]
                .iter()
                .filter(|&&i| tau[i] > 0.5 + 1e-9 && tau[i] < 7.5 - 1e-9)
                .count();
            saturated_pattern &= inner <= 1;
        } else if cp_end.is_none() {
            let rep = *planner.report();
            cp_end = Some((time, x, rep));
        }
        let tq = plant.torques(&x, &v, &tau);
        for _ in 0..4 {
            plant.integrate(&mut x, &mut v, &tq, 2.5e-4);
        }
        time += 1e-3;
        if ph == Phase::Hold {
            break;
        }
    }
    let (tc, xc, rep) = cp_end.expect("connecting path ends");
    println!(
        "\nTable 2 (thesis vs this implementation), cable B broken, tau in [0.5, 7.5] N, m = 3 kg"
    );
    println!("quantity | thesis t_f | ours t_f | thesis t_c | ours t_c");
    println!("x [m] | 0.378 | {:.3} | 0.424 | {:.3}", p0[0], xc[0]);
    println!("y [m] | 0.125 | {:.3} | 0.192 | {:.3}", p0[1], xc[1]);
    println!("d [m] | 1.186 | {dist:.3} | 1.263 | {:.3}", rep.distance_m);
    println!(
        "v_r [m/s] | -0.411 | {:.3} | 0.32 | {:.3}",
        -0.411, rep.v_r_m_s
    );
    println!(
        "v_t [m/s] | -0.613 | -0.613 | 0.7e-3 | {:.1e} (our t = r turned +90 deg: sign flipped)",
        -rep.v_t_m_s
    );
    println!("t_c - t_f [s] | (not given) | | | {tc:.3}");
    println!(
        "connecting-path cycles with each cable at tau_max (7.5 N): {at_max:?}; at tau_min: {at_min:?} (thesis: vertex A at max, C and D at min)"
    );
    // d(t_f) = |p0 - SP| = 1.186 m is not asserted: p0 and SP are this test's inputs (the
    // thesis's own numbers), so it would check the thesis's arithmetic, not this code. What the
    // code produces is the state at t_c: the distance of the plant (the test's own simulator,
    // not the planner) to SP when the connecting path ends, against the thesis's d(t_c) =
    // 1.263 m (given to 3 decimals; 5 mm tolerance). Its x, y and v_r at t_c are not
    // reproduced (printed above: the thesis does not give its integration or its t axis).
    let d_c = (xc[0] - sp[0]).hypot(xc[1] - sp[1]);
    assert!(
        (d_c - 1.263).abs() < 5e-3,
        "d(t_c) = {d_c:.4} m, thesis 1.263 m"
    );
    assert!(
        saturated_pattern,
        "connecting-path tensions are a vertex of the LP box"
    );
    assert!(
        rep.v_t_m_s.abs() < 1e-3 + 1e-2,
        "connecting path ends with small v_t"
    );

    // 4.2.1 / 4.2.3: sector table (12 sectors, rays every 10 deg) and the polynomial law from CP
    let table = SectorTable::compute(&robot, &broken, &settings, 12, 3, 0.02).unwrap();
    let sector = table.sector_of(&xc);
    println!(
        "CP lies in sector {sector} of 12 (thesis: 'the central sector of the first quadrant')"
    );
    let LawStatus::Feasible(law) = plan_straight_law(&table, &xc, rep.v_r_m_s, robot.mass_kg())
    else {
        panic!("no law from the CP state");
    };
    let (d_start, v_start, _) = law.sample(0.0);
    assert!((d_start - rep.distance_m).abs() < 1e-9 && (v_start + rep.v_r_m_s).abs() < 1e-9);
    let (d_end, v_end, a_end) = law.sample(law.duration_s);
    assert!(d_end.abs() < 1e-9 && v_end.abs() < 1e-9 && a_end.abs() < 1e-9);
    println!(
        "polynomial law CP -> SP: duration {:.3} s (thesis Fig. 4.6: not tabulated)",
        law.duration_s
    );
    // the table bounds are conservative for the actual line CP -> SP: the true WEC contains the planned force
    let dir = [
        -(xc[0] - sp[0]) / rep.distance_m,
        -(xc[1] - sp[1]) / rep.distance_m,
        0.0,
    ];
    let mut probe = LinearRecovery::new(&robot, &broken, settings).unwrap();
    for k in 0..=200 {
        let (dk, _, ak) = law.sample(law.duration_s * f64::from(k) / 200.0);
        if dk < 0.03 {
            continue;
        }
        let p = [sp[0] - dir[0] * dk, sp[1] - dir[1] * dk];
        let (lo, hi) = probe
            .wec_along(&PlatformState::from_slices(&p, &[0.0, 0.0]).unwrap(), &dir)
            .unwrap();
        let f = -robot.mass_kg() * ak;
        assert!(
            f >= lo - 1e-6 && f <= hi + 1e-6,
            "planned force {f} outside the WEC [{lo}, {hi}] at d = {dk}"
        );
    }

    // JSON round trip, stale hash and wrong scenario are typed errors
    let dir_tmp = std::env::temp_dir().join(format!("recovery_linear_{}", std::process::id()));
    std::fs::create_dir_all(&dir_tmp).unwrap();
    let path = dir_tmp.join("sectors.json");
    table.save(&path).unwrap();
    assert_eq!(SectorTable::load(&path, &robot, &broken).unwrap(), table);
    let other = config("planar_square_4");
    assert!(matches!(
        SectorTable::load(&path, &other, &broken),
        Err(RecoveryError::StaleTable { .. })
    ));
    assert!(matches!(
        SectorTable::load(&path, &robot, &[0]),
        Err(RecoveryError::ScenarioMismatch { .. })
    ));
    std::fs::remove_dir_all(&dir_tmp).ok();
}

#[test]
fn safe_points_planar_square_and_cube_height() {
    // 4.3.3: x_S = 1 - sqrt3/3, y_S = -1 + sqrt3/3 fixed, z maximising the minimum force in every direction
    let cube = config("spatial_cube_4");
    let mut a = ScenarioAnalyzer::new(&cube, &[3], None).unwrap();
    let (xs, ys) = (1.0 - S3, -1.0 + S3);
    let mut best = (f64::NAN, f64::NEG_INFINITY);
    let mut z = -1.95;
    while z <= -0.1 {
        let m = a.margin(&[xs, ys, z]).unwrap();
        if m > best.1 {
            best = (z, m);
        }
        z += 0.001;
    }
    let (zs, ms) = best;
    // The thesis's z_S = -1.169 m is not reproduced (z* above, printed below: about 0.13 m
    // higher). What is checked is that the margin at z* means what it says, against an
    // independent oracle: the capacity margin (`ScenarioAnalyzer::margin`) is the force the
    // cables can add in every direction, i.e. the minimum over all directions d of the largest
    // force along d, which the planner's line-WEC LP (`LinearRecovery::wec_along`, another code
    // path) gives per direction. Over 4000 directions spread on the sphere that minimum is never
    // below the margin and exceeds it by at most the sampling error (0.5 %).
    let sphere: Vec<[f64; 3]> = (0..4000)
        .map(|k| {
            let z = 1.0 - 2.0 * (f64::from(k) + 0.5) / 4000.0;
            let r = (1.0 - z * z).sqrt();
            let phi = f64::from(k) * std::f64::consts::PI * (3.0 - 5f64.sqrt());
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect();
    let mut oracle = LinearRecovery::new(&cube, &[3], RecoverySettings::new([xs, ys, zs])).unwrap();
    for z in [zs, -1.169] {
        let m = a.margin(&[xs, ys, z]).unwrap();
        let st = PlatformState::from_slices(&[xs, ys, z], &[0.0; 3]).unwrap();
        let min_lambda = sphere
            .iter()
            .map(|d| {
                oracle
                    .wec_along(&st, d)
                    .map_or(f64::NEG_INFINITY, |(_, hi)| hi)
            })
            .fold(f64::INFINITY, f64::min);
        println!(
            "  z = {z:.3} m: margin {m:.4} N, min over 4000 directions of lambda_max {min_lambda:.4} N"
        );
        assert!(
            min_lambda >= m - 1e-6 && min_lambda <= m * 1.005 + 1e-3,
            "z = {z}: margin {m} N, line-WEC minimum over directions {min_lambda} N"
        );
    }
    let full = a.safe_point(21).unwrap();
    let m_thesis = a.margin(&[xs, ys, -1.169]).unwrap();
    // variants of "minimum guaranteed force in every direction": min of lambda_max over sampled directions
    let mut probe =
        LinearRecovery::new(&cube, &[3], RecoverySettings::new([xs, ys, -1.169])).unwrap();
    let mut variant = |dirs: &[[f64; 3]]| {
        let mut best = (f64::NAN, f64::NEG_INFINITY);
        let mut z = -1.95;
        while z <= -0.1 {
            let st = PlatformState::from_slices(&[xs, ys, z], &[0.0; 3]).unwrap();
            let m = dirs
                .iter()
                .map(|d| {
                    probe
                        .wec_along(&st, d)
                        .map_or(f64::NEG_INFINITY, |(_, hi)| hi)
                })
                .fold(f64::INFINITY, f64::min);
            if m > best.1 {
                best = (z, m);
            }
            z += 0.002;
        }
        best
    };
    let axes = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let horiz: Vec<[f64; 3]> = (0..72)
        .map(|k| {
            let a = f64::from(k) * 5f64.to_radians();
            [a.cos(), a.sin(), 0.0]
        })
        .collect();
    let (z_axes, m_axes) = variant(&axes);
    let (z_h, m_h) = variant(&horiz);
    println!("\ncube, cable D broken, m = 1 kg, tau in [0.5, 10] N:");
    println!(
        "  thesis z_S = -1.169 m | ours z* = {zs:.3} m (margin {ms:.3} N) on the line x = {xs:.4}, y = {ys:.4}"
    );
    println!("  our margin at the thesis z = -1.169: {m_thesis:.3} N");
    println!("  variant min over +-x,+-y,+-z of lambda_max: z* = {z_axes:.3} m ({m_axes:.3} N)");
    println!("  variant min over horizontal directions (5 deg): z* = {z_h:.3} m ({m_h:.3} N)");
    println!(
        "  unconstrained max-margin point: {:.3?} (margin {:.3} N); thesis x_S, y_S = ({xs:.4}, {ys:.4})",
        full.position_in_world_m, full.capacity_margin_n
    );
    // planar square, cable B broken: max-margin point vs the thesis's (+-sqrt3/3)
    let sq = config("planar_square_4_ch4");
    let mut b = ScenarioAnalyzer::new(&sq, &[1], Some(7.5)).unwrap();
    let spq = b.safe_point(41).unwrap();
    let thesis_m = b.margin(&[-S3, -S3, 0.0]).unwrap();
    println!(
        "planar square, B broken, cap 7.5 N: max-margin point {:.3?} ({:.3} N); thesis SP (-0.577, -0.577) has margin {thesis_m:.3} N",
        spq.position_in_world_m, spq.capacity_margin_n
    );
    assert!(
        spq.capacity_margin_n >= thesis_m - 1e-3,
        "search resolution"
    );
    // the thesis's safe point (+-sqrt3/3) is the maximum-capacity-margin point of the residual triangle
    let p = spq.position_in_world_m;
    assert!(
        (p[0] + S3).abs() < 0.01 && (p[1] + S3).abs() < 0.01,
        "max-margin point {p:?}"
    );
    assert!(
        thesis_m > 0.0,
        "the thesis's safe point is inside the residual workspace"
    );
}
