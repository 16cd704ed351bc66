//! Moving frames of the connecting path: `r` towards the safe point, `t` the
//! tangential direction (4.1 planar), and in 3-D the motion-plane normal `z''`
//! with `t'' = z'' x r` (4.5)-(4.6). Allocation-free helpers on `[f64; 3]`.

/// Dot product.
#[must_use]
pub fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product.
#[must_use]
pub fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean norm.
#[must_use]
pub fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `a / |a|`, or `None` below `eps`.
#[must_use]
pub fn unit(a: &[f64; 3], eps: f64) -> Option<[f64; 3]> {
    let n = norm(a);
    (n > eps).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

/// The frame of the connecting path at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathFrame {
    /// Unit vector from the platform to the safe point.
    pub r: [f64; 3],
    /// Unit tangential direction (planar: `r` turned by +90 deg; 3-D: `z'' x r`).
    pub t: [f64; 3],
    /// Motion-plane normal `z''` (3-D only; planar: `[0, 0, 1]`).
    pub z: [f64; 3],
    /// Radial velocity `v_r = r . v` (m/s).
    pub v_r: f64,
    /// Tangential velocity `v_t = t . v` (m/s; in 3-D `|r x v| >= 0`).
    pub v_t: f64,
    /// Distance to the safe point (m).
    pub distance_m: f64,
}

/// Frame for position `p`, velocity `v`, safe point `sp` (world, m).
/// `None` when the platform is (numerically) at the safe point.
#[must_use]
pub fn path_frame(p: &[f64; 3], v: &[f64; 3], sp: &[f64; 3], planar: bool) -> Option<PathFrame> {
    let d = [sp[0] - p[0], sp[1] - p[1], sp[2] - p[2]];
    let distance_m = norm(&d);
    let r = unit(&d, 1e-9)?;
    let v_r = dot(&r, v);
    if planar {
        let t = [-r[1], r[0], 0.0];
        return Some(PathFrame {
            r,
            t,
            z: [0.0, 0.0, 1.0],
            v_r,
            v_t: dot(&t, v),
            distance_m,
        });
    }
    let n = cross(&r, v);
    match unit(&n, 1e-12) {
        Some(z) => {
            let t = cross(&z, &r);
            Some(PathFrame {
                r,
                t,
                z,
                v_r,
                v_t: dot(&t, v),
                distance_m,
            })
        }
        None => {
            // v parallel to r (or zero): any normal; v_t = 0
            let (t, z) = perpendicular_pair(&r);
            Some(PathFrame {
                r,
                t,
                z,
                v_r,
                v_t: 0.0,
                distance_m,
            })
        }
    }
}

/// Two unit vectors completing `d` (unit) to a right-handed orthonormal basis.
#[must_use]
pub fn perpendicular_pair(d: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    let a = if d[0].abs() <= d[1].abs() && d[0].abs() <= d[2].abs() {
        [1.0, 0.0, 0.0]
    } else if d[1].abs() <= d[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let e1 = cross(d, &a);
    let n = norm(&e1);
    let e1 = [e1[0] / n, e1[1] / n, e1[2] / n];
    let e2 = cross(d, &e1);
    (e1, e2)
}
