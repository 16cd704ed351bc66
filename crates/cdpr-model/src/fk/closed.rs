//! Closed-form forward kinematics for point masses with as many cables as
//! DOF (thesis 2.1.1, 6.38-6.41 generalised): intersection of two circles
//! (planar) or three spheres (spatial) centred on the anchors with radii L_i.
//! Of the two mirror solutions, the one inside the collision box is chosen;
//! if both are inside, the one nearest to the hint (or the box centre).

use crate::robot::{CollisionBox, MotionType, Robot};
use nalgebra::Vector3;

/// Outcome of a forward-kinematics solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FkStatus {
    /// Unique solution inside the collision box.
    Solved,
    /// Both mirror solutions lie inside the box; the one nearest the hint was taken.
    Ambiguous,
    /// A solution exists but lies outside the collision box (returned anyway).
    OutsideBox,
    /// The circles/spheres do not intersect (lengths too short or too long);
    /// the output is the closest point (zero height).
    Unreachable,
    /// The anchors used are coincident (planar) or collinear (spatial).
    Degenerate,
    /// The motion type is not a point mass, or the cable selection is not DOF
    /// distinct valid indices.
    Unsupported,
    /// Least squares: the iteration limit was reached before convergence.
    NotConverged,
}

/// Result of a closed-form solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedFormFk {
    /// Status.
    pub status: FkStatus,
    /// Position (z = 0 for planar), m.
    pub position_in_world: Vector3<f64>,
}

/// Closed-form FK for a point-mass robot using the cables `cables`
/// (exactly DOF distinct indices) with lengths `lengths_m` (indexed by cable,
/// length m). Real-time safe: no allocation, no panic.
pub fn closed_form_fk(
    robot: &Robot,
    cables: &[usize],
    lengths_m: &[f64],
    hint: Option<&Vector3<f64>>,
) -> ClosedFormFk {
    let fail = |status| ClosedFormFk {
        status,
        position_in_world: Vector3::zeros(),
    };
    let motion = robot.motion();
    let dof = motion.dof();
    let m = robot.n_cables();
    let valid = cables.len() == dof
        && !motion.is_rigid()
        && lengths_m.len() == m
        && cables.iter().all(|&c| c < m)
        && (0..cables.len()).all(|a| (a + 1..cables.len()).all(|b| cables[a] != cables[b]));
    if !valid || lengths_m.iter().any(|l| !l.is_finite() || *l < 0.0) {
        return fail(FkStatus::Unsupported);
    }
    let cab = robot.cables();
    let a = |k: usize| cab[cables[k]].anchor_in_world;
    let l = |k: usize| lengths_m[cables[k]];
    let (p1, p2, status_z) = match motion {
        MotionType::PlanarPointMass => {
            let (c1, c2) = (a(0), a(1));
            let d = c2 - c1;
            let dn = d.norm();
            if dn < 1e-12 {
                return fail(FkStatus::Degenerate);
            }
            let ex = d / dn;
            let ey = Vector3::new(-ex.y, ex.x, 0.0);
            let xa = (l(0) * l(0) - l(1) * l(1) + dn * dn) / (2.0 * dn);
            let h2 = l(0) * l(0) - xa * xa;
            let (h, st) = height(h2, l(0));
            (c1 + ex * xa + ey * h, c1 + ex * xa - ey * h, st)
        }
        MotionType::SpatialPointMass => {
            let (c1, c2, c3) = (a(0), a(1), a(2));
            let d12 = c2 - c1;
            let dn = d12.norm();
            if dn < 1e-12 {
                return fail(FkStatus::Degenerate);
            }
            let ex = d12 / dn;
            let d13 = c3 - c1;
            let i = ex.dot(&d13);
            let ey_raw = d13 - ex * i;
            let j = ey_raw.norm();
            if j < 1e-9 * dn.max(1.0) {
                return fail(FkStatus::Degenerate);
            }
            let ey = ey_raw / j;
            let ez = ex.cross(&ey);
            let xa = (l(0) * l(0) - l(1) * l(1) + dn * dn) / (2.0 * dn);
            let ya = (l(0) * l(0) - l(2) * l(2) + i * i + j * j) / (2.0 * j) - i * xa / j;
            let h2 = l(0) * l(0) - xa * xa - ya * ya;
            let (h, st) = height(h2, l(0));
            let base = c1 + ex * xa + ey * ya;
            (base + ez * h, base - ez * h, st)
        }
        _ => return fail(FkStatus::Unsupported),
    };
    let bx = robot.collision_box();
    let (pos, status) = choose_branch(bx, p1, p2, hint);
    ClosedFormFk {
        status: if status_z == FkStatus::Unreachable {
            FkStatus::Unreachable
        } else {
            status
        },
        position_in_world: pos,
    }
}

fn height(h2: f64, scale: f64) -> (f64, FkStatus) {
    if h2 >= 0.0 {
        (h2.sqrt(), FkStatus::Solved)
    } else if h2 > -1e-12 * scale * scale {
        (0.0, FkStatus::Solved)
    } else {
        (0.0, FkStatus::Unreachable)
    }
}

fn choose_branch(
    bx: &CollisionBox,
    p1: Vector3<f64>,
    p2: Vector3<f64>,
    hint: Option<&Vector3<f64>>,
) -> (Vector3<f64>, FkStatus) {
    let in1 = bx.contains(p1.as_slice());
    let in2 = bx.contains(p2.as_slice());
    let target = hint.copied().unwrap_or_else(|| bx.center());
    let nearer = if (p1 - target).norm() <= (p2 - target).norm() {
        p1
    } else {
        p2
    };
    match (in1, in2) {
        (true, false) => (p1, FkStatus::Solved),
        (false, true) => (p2, FkStatus::Solved),
        (true, true) if (p1 - p2).norm() < 1e-9 => (p1, FkStatus::Solved),
        (true, true) => (nearer, FkStatus::Ambiguous),
        (false, false) => (nearer, FkStatus::OutsideBox),
    }
}
