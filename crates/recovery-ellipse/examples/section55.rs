//! Thesis section 5.5 reproduced (stadium, cable 4 broken).
#![allow(clippy::unwrap_used, clippy::expect_used)]
use recovery_ellipse::*;

fn main() {
    let geo = EllipseGeometry {
        anchors_in_world: [
            [0.0, -80.0, 0.0],
            [0.0, 0.0, 0.0],
            [120.0, 0.0, 0.0],
            [120.0, -80.0, 0.0],
        ],
        n_cables: 4,
        broken_cable: 3,
        planar: false,
        mass_kg: 30.0,
        g_m_s2: 9.81,
        tension_min_n: 0.0,
        tension_max_n: 12_000.0,
        box_min_in_world: [0.0, -80.0, -30.0],
        box_max_in_world: [120.0, 0.0, -0.01],
    };
    let pl = EllipsePlanner::new(geo, PlannerSettings::thesis(false)).unwrap();
    let d: [f64; 3] = [72.0, -40.0, -9.0];
    let n = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let n = n.sqrt();
    let v = [7.31 * d[0] / n, 7.31 * d[1] / n, 7.31 * d[2] / n];
    let s = FailureState {
        position_in_world: [84.26, -57.48, -13.53],
        velocity_in_world: v,
    };
    println!("z_max = {:.4}", pl.z_max_in_world());
    println!(
        "v_f,max = {:.4}",
        pl.max_failure_speed_m_s(s.position_in_world)
    );
    println!("omega range = {:?}", pl.omega_range(&s));
    for st in [
        Strategy::Heuristic,
        Strategy::Barycenter,
        Strategy::ThreeVar,
    ] {
        let t0 = std::time::Instant::now();
        let l = pl.select_landing(&s, st);
        let el = t0.elapsed();
        let out = pl.plan(&s, st);
        let ex = out
            .plan
            .map(|p| exact_min_duration(&p, &pl.verify_bounds(), 1e-3));
        println!(
            "{st:?}: {:?} pc = {:.3?} T = {:.3} ({el:?}) verify = {:?} exact T = {:?}",
            l.status,
            l.landing_in_world,
            l.t_min_s,
            out.report
                .map(|r| (r.pass, r.min_tension_n, r.max_tension_n)),
            ex
        );
    }
}
