//! Where the quadrant rule (6.2 with (6.43)) fails, the exact LP (4.2) takes over: on the
//! prototype (A3 cut) at (0.40, 0.70) moving up-right, the rule selects the weight (both
//! cables at `tau_min`), whose force pushes away from the SP (condition 1 violated with
//! the weight): the commanded tensions are then the LP's, with `f_r >= 0` and `f_t`
//! braking `v_t`. Forces computed here from the anchors (independent of the planner).
#![allow(clippy::unwrap_used)]

use cdpr_model::Robot;
use recovery_linear::{ConnectingPathMethod, LinearRecovery, PlatformState, RecoverySettings};

#[test]
fn rule_failing_condition_1_is_replaced_by_the_exact_lp() {
    let robot = Robot::from_toml_path(format!(
        "{}/../../configs/robots/prototype_2dof.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let sp = [0.65, 0.85];
    let mut s = RecoverySettings::new([sp[0], sp[1], 0.0]);
    s.method = ConnectingPathMethod::QuadrantRule { v_max_m_s: 1.5 };
    s.brake_first_if_possible = false; // the connecting path on the first cycle
    let mut pl = LinearRecovery::new(&robot, &[2], s).unwrap();
    let (p, v) = ([0.40, 0.70], [0.3536, 0.3536]);
    let mut tau = [0.0; 3];
    pl.step(&PlatformState::from_slices(&p, &v).unwrap(), &mut tau)
        .unwrap();
    assert!(pl.report().quadrant_rule_overridden, "{:?}", pl.report());
    // forces from the anchors: f = sum tau_i u_i + m g
    let anchors = [[0.43, 1.13], [0.865, 1.13]];
    let mut f = [0.0, -robot.mass_kg() * 9.81];
    for (i, a) in anchors.iter().enumerate() {
        let (dx, dy) = (a[0] - p[0], a[1] - p[1]);
        let l = dx.hypot(dy);
        f[0] += tau[i] * dx / l;
        f[1] += tau[i] * dy / l;
    }
    let (rx, ry) = (sp[0] - p[0], sp[1] - p[1]);
    let d = rx.hypot(ry);
    let r = [rx / d, ry / d];
    let t = [-r[1], r[0]];
    let v_t = t[0] * v[0] + t[1] * v[1];
    let f_r = r[0] * f[0] + r[1] * f[1];
    let f_t = t[0] * f[0] + t[1] * f[1];
    // the rule's choice (weight, cables at tau_min) would push away from the SP
    let w_r = -robot.mass_kg() * 9.81 * r[1]
        + (0..2)
            .map(|i| {
                let (dx, dy) = (anchors[i][0] - p[0], anchors[i][1] - p[1]);
                (dx * r[0] + dy * r[1]) / dx.hypot(dy)
            })
            .sum::<f64>();
    assert!(
        w_r < 0.0,
        "the rule's tensions push away from the SP: {w_r}"
    );
    assert!(f_r >= -1e-9, "LP: f_r = {f_r} >= 0");
    assert!(
        -v_t.signum() * f_t > 0.0,
        "LP: f_t = {f_t} brakes v_t = {v_t}"
    );
    assert!(tau[..2].iter().all(|x| (1.0..=20.0).contains(x)) && tau[2] == 0.0);
}
