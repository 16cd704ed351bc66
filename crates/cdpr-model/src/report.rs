//! Human-readable kinematics report at a pose (for the `cdpr-guard` CLI).
//! Allocates (builds a `String`); not for the real-time path.

use crate::dynamics::Dynamics;
use crate::error::ModelError;
use crate::kinematics::IkStatus;
use crate::robot::Robot;
use crate::tension::{DistributionStatus, distribute_tensions};
use crate::{MAX_CABLES, MAX_DOF};
use std::fmt::Write;

/// Render lengths, unit vectors, S, J and a static tension distribution
/// (gravity only, tensions within the per-cable limits) at pose `x`.
pub fn pose_report(robot: &Robot, x: &[f64]) -> Result<String, ModelError> {
    let n = robot.dof();
    let m = robot.n_cables();
    let zeros = [0.0; MAX_DOF];
    let mut dy = Dynamics::new(robot);
    dy.update(x, &zeros[..n])?;
    let ik = dy.kinematics();
    let mut s = String::new();
    // writing into a String cannot fail
    let _ = writeln!(
        s,
        "robot {} ({}, {} DOF, {} cables, config hash {:016x})",
        robot.name(),
        robot.motion().as_str(),
        n,
        m,
        robot.config_hash()
    );
    let _ = writeln!(s, "pose x = {:?}", x);
    let mut probe = ik.clone();
    if let Ok(IkStatus::ZeroLength { cable }) = probe.update(x) {
        let _ = writeln!(s, "warning: cable {cable} has zero length at this pose");
    }
    let inside = robot
        .collision_box()
        .contains(&x[..robot.motion().point_dim()]);
    let _ = writeln!(s, "inside collision box: {inside}");
    let _ = writeln!(
        s,
        "\ncable  length_m   unit vector u_i (world, towards anchor)"
    );
    for i in 0..m {
        let u = ik.unit_vectors()[i];
        let _ = writeln!(
            s,
            "{i:>5}  {:>9.5}  [{:>8.5}, {:>8.5}, {:>8.5}]",
            ik.lengths_m()[i],
            u.x,
            u.y,
            u.z
        );
    }
    let _ = writeln!(s, "\nstructure matrix S ({n} x {m}), wrench = S tau:");
    let sm = ik.structure_matrix();
    for r in 0..n {
        let row: Vec<String> = (0..m).map(|c| format!("{:>9.5}", sm[(r, c)])).collect();
        let _ = writeln!(s, "  {}", row.join(" "));
    }
    let _ = writeln!(
        s,
        "\nJacobian J = d beta / d x ({m} x {n}), beta_dot = J xi, rad per m (or rad):"
    );
    let jm = dy.jacobian().jacobian();
    for r in 0..m {
        let row: Vec<String> = (0..n).map(|c| format!("{:>10.4}", jm[(r, c)])).collect();
        let _ = writeln!(s, "  {}", row.join(" "));
    }
    // static equilibrium: S tau = -w_ext
    let mut bias = [0.0; MAX_DOF];
    dy.bias_wrench(&zeros[..n], &mut bias[..n]);
    let w: Vec<f64> = bias[..n].iter().map(|b| -b).collect();
    let mut tau = [0.0; MAX_CABLES];
    let st = distribute_tensions(robot, ik, &w, &mut tau[..m])?;
    let _ = writeln!(
        s,
        "\nstatic tensions (gravity only, within per-cable limits):"
    );
    match st {
        DistributionStatus::Feasible => {
            for (i, c) in robot.cables().iter().enumerate() {
                let _ = writeln!(
                    s,
                    "{i:>5}  {:>10.3} N   limits [{}, {}] N",
                    tau[i], c.tension_min_n, c.tension_max_n
                );
            }
        }
        DistributionStatus::Infeasible => {
            let _ = writeln!(s, "  no feasible static tensions at this pose");
        }
    }
    Ok(s)
}
