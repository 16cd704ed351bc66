#![allow(clippy::unwrap_used)]
mod common;
use common::{Plant, load, path_for};
use supervisor::*;
#[test]
fn dbg() {
    let name = std::env::var("R").unwrap_or("stadium_camera".into());
    let cable: usize = std::env::var("C").map(|s| s.parse().unwrap()).unwrap_or(0);
    let v: f64 = std::env::var("V").map(|s| s.parse().unwrap()).unwrap_or(1.8);
    let (params, safe, model) = load(&name);
    let path = path_for(&params, model.home_pose(), v);
    let mut plant = Plant::new(params, &model, path, 1);
    let tb: f64 = std::env::var("T").map(|s| s.parse().unwrap()).unwrap_or(0.35);
    plant.cut_at_s = Some((cable, tb));
    let mut sup = Supervisor::new(params, SupervisorConfig::default(), &safe, RecoveryPlanners::from_robot(&model)).unwrap();
    let mut out = CycleOutput::default();
    let mut cmd = None;
    for k in 0..20000u64 {
        let s = plant.step(cmd.as_ref());
        let mut input = CycleInput::with_sample(s);
        if k == 5 { input.request = OperatorRequest::Arm; }
        sup.step(&input, s.t_mono_ns + 150_000, &mut out);
        cmd = Some(out.command);
        if out.events.mode_changed || k % 1000 == 0 {
            println!("{k} {:?} {:?} p={:.3?} est={:.3?} v={:.3} vest={:.3?} ref={:.3?} T={:.1?} tau={:.1?} est={:.1?} cmd={:.1?}", out.status.mode, out.status.plan_kind, plant.p.as_slice(), out.estimate.position_m, plant.v.norm(), out.estimate.velocity_m_s, out.reference_m, &plant.tension[..params.n_cables], &out.residuals.tension_est_n[..params.n_cables], &out.residuals.tension_est_n[..0], &out.command.tension_n[..params.n_cables]);
        }
    }
}
