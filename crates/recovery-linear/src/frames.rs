//! Moving frames of the connecting path: `r` towards the safe point, `t` the
//! tangential direction (4.1 planar), and in 3-D the motion-plane normal `z''`
//! with `t'' = z'' x r` (4.5)-(4.6). World frame, allocation-free.

use nalgebra::Vector3;

/// The frame of the connecting path at one instant (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PathFrame {
    /// Unit vector from the platform to the safe point.
    pub r: Vector3<f64>,
    /// Unit tangential direction (planar: `r` turned by +90 deg; 3-D: `z'' x r`).
    pub t: Vector3<f64>,
    /// Motion-plane normal `z''` (3-D only; planar: `[0, 0, 1]`).
    pub z: Vector3<f64>,
    /// Radial velocity `v_r = r . v` (m/s).
    pub v_r: f64,
    /// Tangential velocity `v_t = t . v` (m/s; in 3-D `|r x v| >= 0`).
    pub v_t: f64,
    /// Distance to the safe point (m).
    pub distance_m: f64,
}

/// Frame for position `p_in_world`, velocity `v_in_world`, safe point
/// `sp_in_world` (m, m/s). `None` when the platform is (numerically) at the safe point.
pub(crate) fn path_frame(
    p_in_world: &Vector3<f64>,
    v_in_world: &Vector3<f64>,
    sp_in_world: &Vector3<f64>,
    planar: bool,
) -> Option<PathFrame> {
    let d = sp_in_world - p_in_world;
    let distance_m = d.norm();
    let r = d.try_normalize(1e-9)?;
    let v_r = r.dot(v_in_world);
    let (t, z, v_t) = if planar {
        let t = Vector3::new(-r.y, r.x, 0.0);
        (t, Vector3::z(), t.dot(v_in_world))
    } else if let Some(z) = r.cross(v_in_world).try_normalize(1e-12) {
        let t = z.cross(&r);
        (t, z, t.dot(v_in_world))
    } else {
        // v parallel to r (or zero): any normal; v_t = 0
        let (t, z) = perpendicular_pair(&r);
        (t, z, 0.0)
    };
    Some(PathFrame {
        r,
        t,
        z,
        v_r,
        v_t,
        distance_m,
    })
}

/// Two unit vectors `(e1, e2)` completing the unit vector `d` to an orthonormal basis
/// (`e1 = unit(d x a)` with `a` the coordinate axis least aligned with `d`, `e2 = d x e1`).
pub(crate) fn perpendicular_pair(d: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if d.x.abs() <= d.y.abs() && d.x.abs() <= d.z.abs() {
        Vector3::x()
    } else if d.y.abs() <= d.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    // |d x a| >= sqrt(2/3) for a unit d; a zero d (no direction) gets e1 = x
    let e1 = d.cross(&a).try_normalize(0.0).unwrap_or_else(Vector3::x);
    let e2 = d.cross(&e1);
    (e1, e2)
}
