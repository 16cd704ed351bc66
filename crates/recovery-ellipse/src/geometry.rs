//! Robot geometry after the break and its canonical frame.
//!
//! Every case (any of the 4 stadium cables broken, the planar 2-cable case) is mapped onto one
//! canonical frame: the intact anchors lie on the plane `z = 0`, gravity is `-g e_z`, and in the
//! spatial case the intact corner diagonally opposite the broken anchor is the origin (the
//! thesis's `A2`), with the other two intact anchors at `A3 = [l, 0, 0]` and `A1 = [0, -h, 0]`
//! (a proper rotation about the vertical, so reflections are never needed). In the planar case
//! (thesis 6.3) the canonical `x` is the world `x`, the canonical `z` is the world `y` minus the
//! anchor height and the canonical `y` is unused (always 0).
//!
//! Pseudo-tensions are written for any triangle of anchors through the affine maps
//! `L_j(p) = N_j . [x, y, 1]` with `L_j(A_k) = D delta_jk` and `sum_j L_j = D` (`D` = twice the
//! triangle area, `hl` in the thesis; `b - a` in the planar case).

use crate::error::EllipseError;

/// Minimal description of the robot after the break, in world coordinates (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipseGeometry {
    /// Anchors of all cables before the break (4 spatial, 3 planar), world frame, m.
    pub anchors_in_world: [[f64; 3]; 4],
    /// Number of cables before the break (4 spatial, 3 planar).
    pub n_cables: usize,
    /// The broken cable (0-based, config order).
    pub broken_cable: usize,
    /// Planar point mass moving in the world x-y plane (gravity along -y) instead of spatial.
    pub planar: bool,
    /// Point-mass mass, kg.
    pub mass_kg: f64,
    /// Gravity magnitude, m/s^2 (acting along -z spatial, -y planar).
    pub g_m_s2: f64,
    /// Lowest admissible tension of an intact cable, N (the thesis uses 0).
    pub tension_min_n: f64,
    /// Highest admissible tension of an intact cable, N.
    pub tension_max_n: f64,
    /// Collision box, world frame, m (min corner).
    pub box_min_in_world: [f64; 3],
    /// Collision box, world frame, m (max corner).
    pub box_max_in_world: [f64; 3],
}

/// The canonical frame and every derived constant the planner needs (built once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Canonical {
    /// Planar (2 intact cables) or spatial (3 intact cables).
    pub planar: bool,
    /// Number of intact cables (2 or 3).
    pub n_active: usize,
    /// Config index of intact cable `j` (canonical order `A1, A2, A3` spatial; `A1, A2` planar).
    pub cable_index: [usize; 3],
    /// Intact anchors, canonical frame, m.
    pub anchors: [[f64; 3]; 3],
    /// Intact anchors, world frame, m.
    pub anchors_world: [[f64; 3]; 3],
    /// Rows: canonical axes expressed in world. `c = R (w - origin)`.
    pub rot: [[f64; 3]; 3],
    /// Canonical origin in world, m.
    pub origin: [f64; 3],
    /// `N_j = [N_jx, N_jy, N_j0]`: `L_j(x, y) = N_jx x + N_jy y + N_j0`.
    pub n: [[f64; 3]; 3],
    /// `D` (twice the anchor-triangle area, or the planar anchor spacing), m^2 or m.
    pub d: f64,
    /// Side `l` (distance A2-A3), m (spatial) / anchor spacing (planar).
    pub l: f64,
    /// Side `h` (distance A2-A1), m (spatial; 0 planar).
    pub h: f64,
    /// Collision box, canonical, m (lower corner; `[2]` is `-H`).
    pub lo: [f64; 3],
    /// Collision box, canonical, m (upper corner; `[2]` is the box top, before `z_max`).
    pub hi: [f64; 3],
    /// Largest horizontal distance between an intact anchor and the box footprint, m.
    pub d_horizontal_max: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Gravity, m/s^2.
    pub g: f64,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn check_finite(name: &'static str, v: f64) -> Result<(), EllipseError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(EllipseError::InvalidParameter {
            name,
            value: v,
            reason: "must be finite",
        })
    }
}

impl Canonical {
    /// Build the canonical frame (validates the geometry).
    ///
    /// # Errors
    /// Bad counts, indices, non-level or non-rectangular anchors, boxes above the anchors.
    pub fn new(geo: &EllipseGeometry) -> Result<Self, EllipseError> {
        let required = if geo.planar { 3 } else { 4 };
        let motion = if geo.planar {
            "planar point-mass"
        } else {
            "spatial point-mass"
        };
        if geo.n_cables != required {
            return Err(EllipseError::UnsupportedCableCount {
                n_cables: geo.n_cables,
                required,
                motion,
            });
        }
        if geo.broken_cable >= geo.n_cables {
            return Err(EllipseError::BrokenCableOutOfRange {
                index: geo.broken_cable,
                n_cables: geo.n_cables,
            });
        }
        for (name, v) in [
            ("mass_kg", geo.mass_kg),
            ("g_m_s2", geo.g_m_s2),
            ("tension_max_n", geo.tension_max_n),
        ] {
            check_finite(name, v)?;
            if v <= 0.0 {
                return Err(EllipseError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be > 0",
                });
            }
        }
        check_finite("tension_min_n", geo.tension_min_n)?;
        if geo.tension_min_n < 0.0 || geo.tension_min_n >= geo.tension_max_n {
            return Err(EllipseError::InvalidParameter {
                name: "tension_min_n",
                value: geo.tension_min_n,
                reason: "must satisfy 0 <= tension_min_n < tension_max_n",
            });
        }
        for k in 0..3 {
            check_finite("box_min_in_world", geo.box_min_in_world[k])?;
            check_finite("box_max_in_world", geo.box_max_in_world[k])?;
            if (!geo.planar || k < 2) && geo.box_max_in_world[k] <= geo.box_min_in_world[k] {
                return Err(EllipseError::InvalidParameter {
                    name: "box_max_in_world",
                    value: geo.box_max_in_world[k],
                    reason: "must exceed box_min_in_world on every axis",
                });
            }
        }
        let intact: Vec3List = intact_list(geo);
        for a in intact.iter() {
            for c in a {
                check_finite("anchors_in_world", *c)?;
            }
        }
        if geo.planar {
            Self::new_planar(geo, &intact)
        } else {
            Self::new_spatial(geo, &intact)
        }
    }

    fn new_spatial(geo: &EllipseGeometry, intact: &Vec3List) -> Result<Self, EllipseError> {
        let zh = intact.a[0][2];
        for (j, a) in intact.iter().enumerate() {
            if (a[2] - zh).abs() > 1e-9 * (1.0 + zh.abs()) {
                return Err(EllipseError::AnchorsNotLevel {
                    cable: intact.idx[j],
                    height_m: a[2],
                    expected_m: zh,
                });
            }
        }
        // Corner: the intact anchor whose two edges are orthogonal (diagonal to the broken one).
        let mut best = (f64::INFINITY, 0usize);
        for c in 0..3 {
            let e1 = sub(intact.a[(c + 1) % 3], intact.a[c]);
            let e2 = sub(intact.a[(c + 2) % 3], intact.a[c]);
            let (n1, n2) = (norm(e1), norm(e2));
            if n1 <= 0.0 || n2 <= 0.0 {
                return Err(EllipseError::NotRectangleCorner { cos_angle: 1.0 });
            }
            let ca = (dot(e1, e2) / (n1 * n2)).abs();
            if ca < best.0 {
                best = (ca, c);
            }
        }
        if best.0 > 1e-6 {
            return Err(EllipseError::NotRectangleCorner { cos_angle: best.0 });
        }
        let c = best.1;
        let corner = intact.a[c];
        // Pick the x-neighbour so that the other neighbour lies at negative canonical y
        // with a proper rotation (e_y = e_z x e_x).
        let (mut nx, mut ny) = ((c + 1) % 3, (c + 2) % 3);
        let ex_of = |k: usize| {
            let e = sub(intact.a[k], corner);
            let n = norm(e);
            [e[0] / n, e[1] / n, 0.0]
        };
        let ey_of = |ex: [f64; 3]| [-ex[1], ex[0], 0.0];
        let mut ex = ex_of(nx);
        if dot(sub(intact.a[ny], corner), ey_of(ex)) > 0.0 {
            std::mem::swap(&mut nx, &mut ny);
            ex = ex_of(nx);
        }
        let ey = ey_of(ex);
        let rot = [ex, ey, [0.0, 0.0, 1.0]];
        let origin = corner;
        let to_c = |w: [f64; 3]| {
            let d = sub(w, origin);
            [dot(rot[0], d), dot(rot[1], d), dot(rot[2], d)]
        };
        // Canonical order: A1 = y-neighbour, A2 = corner, A3 = x-neighbour.
        let order = [ny, c, nx];
        let mut anchors = [[0.0; 3]; 3];
        let mut anchors_world = [[0.0; 3]; 3];
        let mut cable_index = [0usize; 3];
        for (j, &k) in order.iter().enumerate() {
            anchors[j] = to_c(intact.a[k]);
            anchors_world[j] = intact.a[k];
            cable_index[j] = intact.idx[k];
        }
        let l = anchors[2][0];
        let h = -anchors[0][1];
        // Box: must map onto an axis-aligned canonical box (rotation by a multiple of 90 deg).
        let axis_ok = ex
            .iter()
            .all(|v| v.abs() < 1e-9 || (v.abs() - 1.0).abs() < 1e-9);
        if !axis_ok {
            return Err(EllipseError::NotAxisAligned);
        }
        let p0 = to_c(geo.box_min_in_world);
        let p1 = to_c(geo.box_max_in_world);
        let lo = [p0[0].min(p1[0]), p0[1].min(p1[1]), p0[2].min(p1[2])];
        let hi = [p0[0].max(p1[0]), p0[1].max(p1[1]), p0[2].max(p1[2])];
        if hi[2] > 1e-9 {
            return Err(EllipseError::BoxAboveAnchors {
                box_top_m: geo.box_max_in_world[2],
                anchor_height_m: zh,
            });
        }
        // Barycentric maps for A1 = (0, -h), A2 = (0, 0), A3 = (l, 0): D = h l,
        // L1 = -l y, L3 = h x, L2 = hl - hx + ly (derivation in docs/ellipse-derivation.md).
        let n = [[0.0, -l, 0.0], [-h, l, h * l], [h, 0.0, 0.0]];
        let mut dmax: f64 = 0.0;
        for a in &anchors {
            for &x in &[lo[0], hi[0]] {
                for &y in &[lo[1], hi[1]] {
                    dmax = dmax.max(((x - a[0]).powi(2) + (y - a[1]).powi(2)).sqrt());
                }
            }
        }
        Ok(Self {
            planar: false,
            n_active: 3,
            cable_index,
            anchors,
            anchors_world,
            rot,
            origin,
            n,
            d: h * l,
            l,
            h,
            lo,
            hi,
            d_horizontal_max: dmax,
            mass: geo.mass_kg,
            g: geo.g_m_s2,
        })
    }

    fn new_planar(geo: &EllipseGeometry, intact: &Vec3List) -> Result<Self, EllipseError> {
        let yh = intact.a[0][1];
        if (intact.a[1][1] - yh).abs() > 1e-9 * (1.0 + yh.abs()) {
            return Err(EllipseError::AnchorsNotLevel {
                cable: intact.idx[1],
                height_m: intact.a[1][1],
                expected_m: yh,
            });
        }
        // Order so that a < b (thesis 6.3: A1 = [a, 0], A2 = [b, 0]).
        let (i1, i2) = if intact.a[0][0] <= intact.a[1][0] {
            (0, 1)
        } else {
            (1, 0)
        };
        let (a, b) = (intact.a[i1][0], intact.a[i2][0]);
        if b - a <= 1e-9 {
            return Err(EllipseError::NotRectangleCorner { cos_angle: 1.0 });
        }
        // canonical x = world x, canonical y = 0 (world z unused), canonical z = world y - yh
        let rot = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]];
        let origin = [0.0, yh, 0.0];
        let lo = [geo.box_min_in_world[0], 0.0, geo.box_min_in_world[1] - yh];
        let hi = [geo.box_max_in_world[0], 0.0, geo.box_max_in_world[1] - yh];
        if hi[2] > 1e-9 {
            return Err(EllipseError::BoxAboveAnchors {
                box_top_m: geo.box_max_in_world[1],
                anchor_height_m: yh,
            });
        }
        let anchors = [[a, 0.0, 0.0], [b, 0.0, 0.0], [0.0; 3]];
        let mut anchors_world = [[0.0; 3]; 3];
        anchors_world[0] = intact.a[i1];
        anchors_world[1] = intact.a[i2];
        let cable_index = [intact.idx[i1], intact.idx[i2], usize::MAX];
        // L1 = b - x, L2 = x - a, D = b - a (thesis 6.45-6.46).
        let n = [[-1.0, 0.0, b], [1.0, 0.0, -a], [0.0; 3]];
        let dmax = [lo[0], hi[0]]
            .iter()
            .flat_map(|x| [(x - a).abs(), (x - b).abs()])
            .fold(0.0_f64, f64::max);
        Ok(Self {
            planar: true,
            n_active: 2,
            cable_index,
            anchors,
            anchors_world,
            rot,
            origin,
            n,
            d: b - a,
            l: b - a,
            h: 0.0,
            lo,
            hi,
            d_horizontal_max: dmax,
            mass: geo.mass_kg,
            g: geo.g_m_s2,
        })
    }

    /// World point to canonical.
    #[inline]
    pub fn to_canonical(&self, w: [f64; 3]) -> [f64; 3] {
        let d = sub(w, self.origin);
        [
            dot(self.rot[0], d),
            dot(self.rot[1], d),
            dot(self.rot[2], d),
        ]
    }

    /// World vector (velocity, acceleration) to canonical.
    #[inline]
    pub fn vec_to_canonical(&self, w: [f64; 3]) -> [f64; 3] {
        [
            dot(self.rot[0], w),
            dot(self.rot[1], w),
            dot(self.rot[2], w),
        ]
    }

    /// Canonical vector to world.
    #[inline]
    pub fn vec_to_world(&self, c: [f64; 3]) -> [f64; 3] {
        let r = &self.rot;
        [
            r[0][0] * c[0] + r[1][0] * c[1] + r[2][0] * c[2],
            r[0][1] * c[0] + r[1][1] * c[1] + r[2][1] * c[2],
            r[0][2] * c[0] + r[1][2] * c[1] + r[2][2] * c[2],
        ]
    }

    /// Canonical point to world.
    #[inline]
    pub fn to_world(&self, c: [f64; 3]) -> [f64; 3] {
        let v = self.vec_to_world(c);
        [
            v[0] + self.origin[0],
            v[1] + self.origin[1],
            v[2] + self.origin[2],
        ]
    }

    /// `L_j(x, y)` (thesis: `-l y`, `hl - hx + ly`, `h x`).
    #[inline]
    pub fn l_j(&self, j: usize, x: f64, y: f64) -> f64 {
        self.n[j][0] * x + self.n[j][1] * y + self.n[j][2]
    }

    /// Exact pseudo-tensions `k_j` (thesis 5.10-5.11, 6.45-6.46) at canonical position `p` and
    /// acceleration `a`: `k_j = N_jx (x (zdd+g) - z xdd) + N_jy (y (zdd+g) - z ydd) + N_j0 (zdd+g)`.
    #[inline]
    pub fn pseudo_tensions(&self, p: [f64; 3], a: [f64; 3]) -> [f64; 3] {
        let w = a[2] + self.g;
        let qx = p[0] * w - p[2] * a[0];
        let qy = p[1] * w - p[2] * a[1];
        let mut k = [0.0; 3];
        for (j, kj) in k.iter_mut().enumerate().take(self.n_active) {
            *kj = self.n[j][0] * qx + self.n[j][1] * qy + self.n[j][2] * w;
        }
        k
    }

    /// Pseudo-tension to tension: `tau_j = -m rho_j k_j / (D z)` (thesis 5.10 with `D = hl`).
    #[inline]
    pub fn tension_from_pseudo(&self, j: usize, p: [f64; 3], k: f64) -> f64 {
        let d = sub(self.anchors[j], p);
        -self.mass * norm(d) * k / (self.d * p[2])
    }
}

/// Intact anchors with their config indices.
pub(crate) struct Vec3List {
    pub(crate) a: [[f64; 3]; 3],
    pub(crate) idx: [usize; 3],
    pub(crate) n: usize,
}
impl Vec3List {
    fn iter(&self) -> impl Iterator<Item = &[f64; 3]> {
        self.a.iter().take(self.n)
    }
}
fn intact_list(geo: &EllipseGeometry) -> Vec3List {
    let mut out = Vec3List {
        a: [[0.0; 3]; 3],
        idx: [0; 3],
        n: 0,
    };
    for i in 0..geo.n_cables {
        if i != geo.broken_cable && out.n < 3 {
            out.a[out.n] = geo.anchors_in_world[i];
            out.idx[out.n] = i;
            out.n += 1;
        }
    }
    out
}
