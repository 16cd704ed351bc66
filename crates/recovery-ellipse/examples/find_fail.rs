//! Diagnosis: search random OUT states for barycenter plans failing verification.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use recovery_ellipse::*;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots/stadium_camera.toml");
    let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
    let geo = EllipseGeometry::from_robot(&robot, 3, None).unwrap();
    let pl = EllipsePlanner::new(geo, PlannerSettings::thesis(false)).unwrap();
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200_000);
    let fails: Vec<String> = (0..n)
        .into_par_iter()
        .filter_map(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(i);
            let (c, lim) = (pl.canonical(), pl.limits());
            let p = loop {
                let p = [
                    120.0 * rng.random::<f64>(),
                    -80.0 * rng.random::<f64>(),
                    -30.0 + (lim.z_hi + 30.0) * rng.random::<f64>(),
                ];
                if !(0..3).all(|j| c.l_j(j, p[0], p[1]) > 0.0) && limits::inside_box(c, lim, p) {
                    break p;
                }
            };
            let vmax = limits::v_f_max(c, lim, p);
            let z = 2.0 * rng.random::<f64>() - 1.0;
            let th = std::f64::consts::TAU * rng.random::<f64>();
            let s = (1.0 - z * z).sqrt();
            let vm = vmax * rng.random::<f64>();
            let v = [vm * s * th.cos(), vm * s * th.sin(), vm * z];
            let l = pl.select_canonical(p, v, Strategy::Barycenter).ok()?;
            let plan = pl.plan_from_landing(p, v, &l, None)?;
            let rep = verify_plan(&plan, &pl.verify_bounds(), 1e-2);
            (!rep.pass).then(|| {
                format!(
                    "p {p:?} v {v:?} landing {l:?} r {:?} rep {rep:?}",
                    plan.ellipse().r
                )
            })
        })
        .collect();
    println!("{} failures of {n}", fails.len());
    for f in fails.iter().take(5) {
        println!("{f}");
    }
}
