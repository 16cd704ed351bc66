//! Reference values for the Python bit-for-bit tests: reads a JSON list of requests on stdin,
//! answers each by calling the Rust crates directly (not through the bindings), and prints a
//! JSON list of results. Every float crosses as its IEEE-754 bit pattern (u64), both ways.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::Read;

use _native::adapters::default_safe_point;
use cdpr_model::Robot;
use cdpr_model::fk::{LmSolver, closed_form_fk};
use cdpr_model::kinematics::Kinematics;
use nalgebra::DMatrix;
use recovery_ellipse::verify::with_duration;
use recovery_ellipse::{
    EllipseGeometry, EllipsePlanner, FailureState, PlannerSettings, Strategy, exact_min_duration,
    verify_plan,
};
use recovery_linear::{LinearRecovery, PlatformState, RecoverySettings};
use serde_json::{Value, json};
use wec_zonotope::{ClarabelWec, TensionDistributor, WecSolver, WrenchZonotope};

fn f(v: &Value) -> f64 {
    f64::from_bits(v.as_u64().expect("float bits"))
}
fn fv(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(f).collect()
}
fn b(x: f64) -> Value {
    json!(x.to_bits())
}
fn bv(x: &[f64]) -> Value {
    Value::Array(x.iter().map(|v| b(*v)).collect())
}
fn opt(v: &Value) -> Option<Vec<f64>> {
    if v.is_null() { None } else { Some(fv(v)) }
}
/// Row-major `n x m` matrix.
fn mat(v: &Value) -> DMatrix<f64> {
    let n = v["n"].as_u64().unwrap() as usize;
    let m = v["m"].as_u64().unwrap() as usize;
    DMatrix::from_row_slice(n, m, &fv(&v["data"]))
}
fn robot(r: &Value) -> Robot {
    Robot::from_toml_path(r["config"].as_str().unwrap()).unwrap()
}
fn strategy(s: &str) -> Strategy {
    match s {
        "heuristic" => Strategy::Heuristic,
        "barycenter" => Strategy::Barycenter,
        _ => Strategy::ThreeVar,
    }
}
fn p3(v: &[f64]) -> [f64; 3] {
    let mut p = [0.0; 3];
    p[..v.len()].copy_from_slice(v);
    p
}

fn answer(r: &Value) -> Value {
    match r["fn"].as_str().unwrap() {
        "ik" => {
            let rb = robot(r);
            let mut k = Kinematics::new(&rb);
            k.update(&fv(&r["pose"])).unwrap();
            let s = k.structure_matrix();
            let rows: Vec<f64> = (0..s.nrows())
                .flat_map(|i| (0..s.ncols()).map(move |j| s[(i, j)]))
                .collect();
            let u: Vec<f64> = k
                .unit_vectors()
                .iter()
                .flat_map(|u| u.iter().copied())
                .collect();
            json!({"lengths": bv(k.lengths_m()), "S": bv(&rows), "u": bv(&u)})
        }
        "fk" => {
            let rb = robot(r);
            let l = fv(&r["lengths"]);
            let (n, m) = (rb.dof(), rb.n_cables());
            let sel: Vec<usize> = match r["cables"].as_array() {
                Some(a) => a.iter().map(|c| c.as_u64().unwrap() as usize).collect(),
                None => (0..m).collect(),
            };
            let x0 = opt(&r["hint"]).unwrap_or_else(|| rb.home_pose().to_vec());
            if !rb.motion().is_rigid() && sel.len() == n {
                let mut h = nalgebra::Vector3::zeros();
                for (k, v) in x0.iter().enumerate() {
                    h[k] = *v;
                }
                let o = closed_form_fk(&rb, &sel, &l, Some(&h));
                let p: Vec<f64> = o.position_in_world.iter().take(n).copied().collect();
                return json!({"pose": bv(&p)});
            }
            let active = sel.iter().fold(0u16, |a, &c| a | (1u16 << c));
            let mut x = vec![0.0; n];
            LmSolver::new(&rb).solve(&l, active, &x0, &mut x).unwrap();
            json!({"pose": bv(&x)})
        }
        "wec" => {
            let s = mat(&r["S"]);
            let (n, m) = s.shape();
            let (lo, hi, d, w) = (
                fv(&r["tau_min"]),
                fv(&r["tau_max"]),
                fv(&r["d"]),
                opt(&r["w_ext"]),
            );
            let (mut tmax, mut tmin) = (vec![0.0; m], vec![0.0; m]);
            let mut solver: Box<dyn WecSolver> = if r["method"] == "lp" {
                Box::new(ClarabelWec::new(n, m).unwrap())
            } else {
                Box::new(WrenchZonotope::new(n, m).unwrap())
            };
            let res = solver
                .solve_wec(
                    s.as_view(),
                    &lo,
                    &hi,
                    w.as_deref(),
                    &d,
                    &mut tmax,
                    &mut tmin,
                )
                .unwrap();
            json!({"lambda_max": b(res.lambda_max), "lambda_min": b(res.lambda_min),
                   "tau_at_max": bv(&tmax), "tau_at_min": bv(&tmin), "status": format!("{:?}", res.status)})
        }
        "margin" => {
            let s = mat(&r["S"]);
            let (n, m) = s.shape();
            let mut z = WrenchZonotope::new(n, m).unwrap();
            z.compute(
                s.as_view(),
                &fv(&r["tau_min"]),
                &fv(&r["tau_max"]),
                opt(&r["w_ext"]).as_deref(),
            )
            .unwrap();
            let res = z.capacity_margin(opt(&r["w_req"]).as_deref()).unwrap();
            json!({"margin": b(res.margin)})
        }
        "zonotope" => {
            let s = mat(&r["S"]);
            let (n, m) = s.shape();
            let mut z = WrenchZonotope::new(n, m).unwrap();
            z.compute(
                s.as_view(),
                &fv(&r["tau_min"]),
                &fv(&r["tau_max"]),
                opt(&r["w_ext"]).as_deref(),
            )
            .unwrap();
            let rows = z.n_half_spaces();
            let (mut nn, mut dd) = (vec![0.0; rows * n], vec![0.0; rows]);
            z.h_rep_into(&mut nn, &mut dd).unwrap();
            json!({"normals": bv(&nn), "offsets": bv(&dd)})
        }
        "distribution" => {
            let s = mat(&r["S"]);
            let (n, m) = s.shape();
            let mut tau = vec![0.0; m];
            let w_req = opt(&r["w_req"]).unwrap_or_else(|| vec![0.0; n]);
            TensionDistributor::new(n, m)
                .unwrap()
                .distribute(
                    s.as_view(),
                    &fv(&r["tau_min"]),
                    &fv(&r["tau_max"]),
                    &w_req,
                    opt(&r["w_ext"]).as_deref(),
                    &mut tau,
                )
                .unwrap();
            json!({"tau": bv(&tau)})
        }
        "ellipse" => {
            let rb = robot(r);
            let geo =
                EllipseGeometry::from_robot(&rb, r["broken"].as_u64().unwrap() as usize, None)
                    .unwrap();
            let set = PlannerSettings::thesis(geo.planar);
            let pl = EllipsePlanner::new(geo, set).unwrap();
            let s = FailureState {
                position_in_world: p3(&fv(&r["p_f"])),
                velocity_in_world: p3(&fv(&r["v_f"])),
            };
            let out = pl.plan(&s, strategy(r["strategy"].as_str().unwrap()));
            let Some(mut plan) = out.plan else {
                return json!({"status": format!("{:?}", out.status)});
            };
            if r["exact_time"].as_bool().unwrap() {
                let t = exact_min_duration(&plan, &pl.verify_bounds(), set.verify_dt_s);
                plan = with_duration(&plan, t);
            }
            let ts = fv(&r["t"]);
            let (mut p, mut v, mut a, mut tau) = (vec![], vec![], vec![], vec![]);
            let mut row = vec![0.0; rb.n_cables()];
            for &t in &ts {
                let (pi, vi, ai) = plan.sample(t);
                p.extend_from_slice(&pi);
                v.extend_from_slice(&vi);
                a.extend_from_slice(&ai);
                if !plan.feedforward_tensions(t, &mut row) {
                    row.fill(f64::NAN);
                }
                tau.extend_from_slice(&row);
            }
            let rep = verify_plan(&plan, &pl.verify_bounds(), f(&r["dt"]));
            let lim = pl.limits();
            json!({"status": "Feasible", "center": bv(&plan.landing_point_in_world()), "duration": b(plan.duration_s()),
                   "omega": b(plan.ellipse().omega), "amplitude": bv(&plan.ellipse().r), "p": bv(&p), "v": bv(&v), "a": bv(&a),
                   "tau": bv(&tau), "min_tension": b(rep.min_tension_n), "max_tension": b(rep.max_tension_n),
                   "passed": rep.pass, "z_max": b(pl.z_max_in_world()), "cos_beta_max": b(lim.cos_beta_max),
                   "v_f_max": b(pl.max_failure_speed_m_s(s.position_in_world))})
        }
        "linear" => {
            let rb = robot(r);
            let broken: Vec<usize> = r["broken"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_u64().unwrap() as usize)
                .collect();
            let sp =
                opt(&r["safe_point"]).map_or_else(|| default_safe_point(&rb, &broken), |v| p3(&v));
            let mut set = RecoverySettings::new(sp);
            set.tension_max_after_failure_n = if r["tension_max_after"].is_null() {
                None
            } else {
                Some(f(&r["tension_max_after"]))
            };
            let mut lr = LinearRecovery::new(&rb, &broken, set).unwrap();
            let mut out = vec![];
            let mut tau = vec![0.0; rb.n_cables()];
            for st in r["states"].as_array().unwrap() {
                let s = PlatformState::from_slices(&fv(&st["pose"]), &fv(&st["twist"])).unwrap();
                lr.step(&s, &mut tau).unwrap();
                out.extend_from_slice(&tau);
            }
            json!({"tau": bv(&out), "tension_max_after": bv(lr.tension_max_n())})
        }
        other => panic!("unknown request {other}"),
    }
}

fn main() {
    let mut text = String::new();
    std::io::stdin().read_to_string(&mut text).unwrap();
    let reqs: Vec<Value> = serde_json::from_str(&text).unwrap();
    let out: Vec<Value> = reqs.iter().map(answer).collect();
    println!("{}", serde_json::to_string(&out).unwrap());
}
