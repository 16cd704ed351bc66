//! Robot geometry after the break and its canonical frame.
//!
//! Every case (any of the 4 stadium cables broken, the planar 2-cable case) is mapped onto one
//! canonical frame: gravity is `-g e_z`, level intact anchors lie on the plane `z = 0` (uneven
//! ones on the anchor plane / line `z = P(x, y)`, D.13 / D.14), and in the
//! spatial case the intact corner diagonally opposite the broken anchor is the origin (the
//! thesis's `A2`), with the other two intact anchors at `A3 = [l, 0, 0]` and `A1 = [0, -h, 0]`
//! (a proper rotation about the vertical, so reflections are never needed). In the planar case
//! (thesis 6.3) the canonical `x` is the world `x`, the canonical `z` is the world `y` minus the
//! height of the first intact anchor and the canonical `y` is unused (always 0).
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
    /// Anchor plane through the 3 intact anchors, canonical: height
    /// `P(x, y) = plane[0] x + plane[1] y + plane[2]`, m (all zero for level anchors;
    /// planar: the anchor line `z = plane[0] x + plane[2]`, `plane[1] = 0`). See
    /// docs/ellipse-derivation.md D.13, D.14.
    pub plane: [f64; 3],
    /// `|n'| = sqrt(1 + plane[0]^2 + plane[1]^2)`: upper bound of `h / rho_j` (D.13, D.14;
    /// 1 level).
    pub gamma_hi: f64,
    /// Canonical `[x, y]` of the heuristic corner anchor `A2` (the intact anchor diagonal to
    /// the broken one; the origin for the rectangle frame), m.
    pub corner_xy: [f64; 2],
    /// Collision-box footprint corners, canonical `[x, y]`, m (planar: the two x ends).
    pub footprint: [[f64; 2]; 4],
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
    /// Bad counts, indices or parameters, degenerate anchors, boxes above the anchor plane/line.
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
        // Frame: for an axis-aligned rectangle corner (horizontal projection) the thesis frame
        // of D.1 (proper rotation about the vertical by a multiple of 90 deg, origin at the
        // corner A2); for any other footprint the world axes with the origin at A2, the intact
        // anchor diagonal to the broken one (D.13).
        let (rot, order) = match rectangle_frame(intact) {
            Some(f) => f,
            None => (
                [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                general_order(intact, geo.anchors_in_world[geo.broken_cable]),
            ),
        };
        let origin = intact.a[order[1]];
        let to_c = |w: [f64; 3]| {
            let d = sub(w, origin);
            [dot(rot[0], d), dot(rot[1], d), dot(rot[2], d)]
        };
        let mut anchors = [[0.0; 3]; 3];
        let mut anchors_world = [[0.0; 3]; 3];
        let mut cable_index = [0usize; 3];
        for (j, &k) in order.iter().enumerate() {
            anchors[j] = to_c(intact.a[k]);
            anchors_world[j] = intact.a[k];
            cable_index[j] = intact.idx[k];
        }
        // Barycentric maps of the horizontal anchor triangle: L_j(A_k) = D delta_jk, D > 0
        // (D.1, D.13). Rectangle: D = h l, L1 = -l y, L2 = hl - hx + ly, L3 = h x.
        let xy = |j: usize| [anchors[j][0], anchors[j][1]];
        let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        let (p1, p2, p3) = (xy(0), xy(1), xy(2));
        let d_raw = cross(
            [p2[0] - p1[0], p2[1] - p1[1]],
            [p3[0] - p1[0], p3[1] - p1[1]],
        );
        let scale2 = anchors
            .iter()
            .map(|a| a[0] * a[0] + a[1] * a[1])
            .fold(0.0_f64, f64::max);
        if !(d_raw.abs() > 1e-9 * scale2) {
            return Err(EllipseError::DegenerateAnchors {
                twice_area_m2: d_raw.abs(),
            });
        }
        let sg = if d_raw > 0.0 { 1.0 } else { -1.0 };
        // L_j(p) = cross(P_{j+1} - p, P_{j+2} - p) = cross(P_{j+1}, P_{j+2}) + cross(P_{j+2} - P_{j+1}, p)
        let pts = [p1, p2, p3];
        let n: [[f64; 3]; 3] = core::array::from_fn(|j| {
            let (a, b) = (pts[(j + 1) % 3], pts[(j + 2) % 3]);
            let e = [b[0] - a[0], b[1] - a[1]];
            [-sg * e[1], sg * e[0], sg * cross(a, b)]
        });
        let d = sg * d_raw;
        // Anchor plane P(x, y) = sum_j L_j(x, y) z_j / D (exactly zero for level anchors).
        let mut plane = [0.0; 3];
        for (k, pk) in plane.iter_mut().enumerate() {
            *pk = (0..3).map(|j| n[j][k] * anchors[j][2]).sum::<f64>() / d;
        }
        let p0 = to_c(geo.box_min_in_world);
        let p1b = to_c(geo.box_max_in_world);
        let lo = [p0[0].min(p1b[0]), p0[1].min(p1b[1]), p0[2].min(p1b[2])];
        let hi = [p0[0].max(p1b[0]), p0[1].max(p1b[1]), p0[2].max(p1b[2])];
        let footprint = [
            [lo[0], lo[1]],
            [hi[0], lo[1]],
            [hi[0], hi[1]],
            [lo[0], hi[1]],
        ];
        // The box top must be below the anchor plane somewhere over the footprint (level:
        // below the anchors); where the plane dips below it, the height limit z_max (D.13e)
        // cuts the box.
        let ph_max = footprint
            .iter()
            .map(|c| plane[0] * c[0] + plane[1] * c[1] + plane[2])
            .fold(f64::NEG_INFINITY, f64::max);
        if hi[2] - ph_max > 1e-9 {
            return Err(EllipseError::BoxAboveAnchors {
                box_top_m: geo.box_max_in_world[2],
                anchor_height_m: ph_max + origin[2],
            });
        }
        let mut dmax: f64 = 0.0;
        for a in &anchors {
            for c in &footprint {
                dmax = dmax.max(((c[0] - a[0]).powi(2) + (c[1] - a[1]).powi(2)).sqrt());
            }
        }
        let hdist = |j: usize| {
            let e = [anchors[j][0] - anchors[1][0], anchors[j][1] - anchors[1][1]];
            (e[0] * e[0] + e[1] * e[1]).sqrt()
        };
        Ok(Self {
            planar: false,
            n_active: 3,
            cable_index,
            anchors,
            anchors_world,
            rot,
            origin,
            n,
            d,
            l: hdist(2),
            h: hdist(0),
            lo,
            hi,
            d_horizontal_max: dmax,
            plane,
            gamma_hi: (1.0 + plane[0] * plane[0] + plane[1] * plane[1]).sqrt(),
            corner_xy: [anchors[1][0], anchors[1][1]],
            footprint,
            mass: geo.mass_kg,
            g: geo.g_m_s2,
        })
    }

    fn new_planar(geo: &EllipseGeometry, intact: &Vec3List) -> Result<Self, EllipseError> {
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
        // with yh the height of the first intact anchor (both anchors at z = 0 when level).
        let yh = intact.a[0][1];
        let rot = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]];
        let origin = [0.0, yh, 0.0];
        let (za, zb) = (intact.a[i1][1] - yh, intact.a[i2][1] - yh);
        // Anchor line z = P(x) = s (x - a) + z_a (D.14; exactly zero for level anchors).
        let slope = (zb - za) / (b - a);
        let plane = [slope, 0.0, za - slope * a];
        let lo = [geo.box_min_in_world[0], 0.0, geo.box_min_in_world[1] - yh];
        let hi = [geo.box_max_in_world[0], 0.0, geo.box_max_in_world[1] - yh];
        // The box top must be below the anchor line somewhere over the box's x range (level:
        // below the anchors); where the line dips below it, z_max (D.14) cuts the box.
        let ph_max = (plane[0] * lo[0]).max(plane[0] * hi[0]) + plane[2];
        if hi[2] - ph_max > 1e-9 {
            return Err(EllipseError::BoxAboveAnchors {
                box_top_m: geo.box_max_in_world[1],
                anchor_height_m: ph_max + yh,
            });
        }
        let anchors = [[a, 0.0, za], [b, 0.0, zb], [0.0; 3]];
        let mut anchors_world = [[0.0; 3]; 3];
        anchors_world[0] = intact.a[i1];
        anchors_world[1] = intact.a[i2];
        let cable_index = [intact.idx[i1], intact.idx[i2], usize::MAX];
        // L1 = b - x, L2 = x - a, D = b - a (thesis 6.45-6.46; horizontal projection, D.14).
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
            plane,
            gamma_hi: (1.0 + slope * slope).sqrt(),
            corner_xy: [a, 0.0],
            footprint: [[lo[0], 0.0], [hi[0], 0.0], [hi[0], 0.0], [lo[0], 0.0]],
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

    /// Height of the anchor plane above the canonical point `(x, y)`: `P(x, y)`, m (D.13).
    #[inline]
    pub fn plane_height(&self, x: f64, y: f64) -> f64 {
        self.plane[0] * x + self.plane[1] * y + self.plane[2]
    }

    /// The anchor plane in world coordinates: `z = c[0] x + c[1] y + c[2]` (m; spatial; for
    /// the planar case the anchor line `y = c[0] x + c[2]`, `c[1] = 0`).
    pub fn anchor_plane_in_world(&self) -> [f64; 3] {
        if self.planar {
            // canonical x = world x, canonical z = world y - origin_y
            return [self.plane[0], 0.0, self.plane[2] + self.origin[1]];
        }
        let (r, o, pl) = (&self.rot, &self.origin, &self.plane);
        let gx = pl[0] * r[0][0] + pl[1] * r[1][0];
        let gy = pl[0] * r[0][1] + pl[1] * r[1][1];
        [gx, gy, pl[2] + o[2] - gx * o[0] - gy * o[1]]
    }

    /// Vertical depth of the canonical point `p` below the anchor plane,
    /// `h(p) = P(x, y) - z`, m (`-z` for level anchors).
    #[inline]
    pub fn depth_below_plane(&self, p: [f64; 3]) -> f64 {
        self.plane_height(p[0], p[1]) - p[2]
    }

    /// Natural frequency squared of an ellipse centred at canonical `pc`:
    /// `omega^2 = g / h(pc)` (D.13; `-g / z_c` level), rad^2/s^2. `None` unless `pc` is below
    /// the anchor plane.
    #[inline]
    pub fn omega_sq_at(&self, pc: [f64; 3]) -> Option<f64> {
        let h = self.depth_below_plane(pc);
        (h > 0.0).then(|| self.g / h)
    }

    /// Sheared coordinates of a canonical point, `[x, y, z - P(x, y)]` (the anchor plane
    /// becomes `z' = 0`; D.13).
    #[inline]
    pub fn shear_point(&self, p: [f64; 3]) -> [f64; 3] {
        [p[0], p[1], p[2] - self.plane_height(p[0], p[1])]
    }

    /// Sheared canonical vector (velocity, acceleration): `[vx, vy, vz - gx vx - gy vy]`.
    #[inline]
    pub fn shear_vec(&self, v: [f64; 3]) -> [f64; 3] {
        [
            v[0],
            v[1],
            v[2] - self.plane[0] * v[0] - self.plane[1] * v[1],
        ]
    }

    /// Highest canonical height `z_max` such that every point of the box footprint at or
    /// below it sees every intact cable with `h / rho_j >= c` (D.13: the 8 vertices of a box
    /// inside the convex cone of each anchor; `-d c / sqrt(1 - c^2)` for level anchors).
    /// Planar (D.14): the same with the 4 corners of the box rectangle in the vertical plane
    /// and the wedge of each of the 2 anchors. `c` in `(0, 1)`.
    pub fn z_top_for_ratio(&self, c: f64) -> f64 {
        let q = 1.0 - c * c;
        if self.planar && self.plane.iter().all(|&x| x == 0.0) {
            return -self.d_horizontal_max * c / q.sqrt();
        }
        let mut z = f64::INFINITY;
        for f in &self.footprint {
            let ph = self.plane_height(f[0], f[1]);
            for a in self.anchors.iter().take(self.n_active) {
                let d2 = (f[0] - a[0]).powi(2) + (f[1] - a[1]).powi(2);
                let s = ph - a[2];
                // (s + u)^2 = c^2 (d^2 + u^2), u = a_z - z: the root with s + u > 0
                let u = (-s + c * (s * s + q * d2).sqrt()) / q;
                z = z.min(a[2] - u);
            }
        }
        z
    }

    /// Exact pseudo-tensions `k_j` (thesis 5.10-5.11, 6.45-6.46; D.13 in sheared coordinates)
    /// at canonical position `p` and acceleration `a`:
    /// `k_j = N_jx (x (zdd'+g) - z' xdd) + N_jy (y (zdd'+g) - z' ydd) + N_j0 (zdd'+g)`.
    #[inline]
    pub fn pseudo_tensions(&self, p: [f64; 3], a: [f64; 3]) -> [f64; 3] {
        let (p, a) = (self.shear_point(p), self.shear_vec(a));
        let w = a[2] + self.g;
        let qx = p[0] * w - p[2] * a[0];
        let qy = p[1] * w - p[2] * a[1];
        let mut k = [0.0; 3];
        for (j, kj) in k.iter_mut().enumerate().take(self.n_active) {
            *kj = self.n[j][0] * qx + self.n[j][1] * qy + self.n[j][2] * w;
        }
        k
    }

    /// Pseudo-tension to tension: `tau_j = -m rho_j k_j / (D z')` (thesis 5.10 with `D = hl`;
    /// `z' = z - P(x, y)`, D.13), `rho_j` the true cable length.
    #[inline]
    pub fn tension_from_pseudo(&self, j: usize, p: [f64; 3], k: f64) -> f64 {
        let d = sub(self.anchors[j], p);
        -self.mass * norm(d) * k / (self.d * self.shear_point(p)[2])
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

/// Thesis frame for an axis-aligned rectangle corner of the horizontal projection: rotation
/// rows and the canonical order `[A1, A2, A3]` (indices into `intact`); `None` otherwise.
fn rectangle_frame(intact: &Vec3List) -> Option<([[f64; 3]; 3], [usize; 3])> {
    let hor = |k: usize, c: usize| {
        let e = sub(intact.a[k], intact.a[c]);
        [e[0], e[1], 0.0]
    };
    // Corner: the intact anchor whose two horizontal edges are orthogonal.
    let mut best = (f64::INFINITY, 0usize);
    for c in 0..3 {
        let e1 = hor((c + 1) % 3, c);
        let e2 = hor((c + 2) % 3, c);
        let (n1, n2) = (norm(e1), norm(e2));
        if !(n1 > 0.0 && n2 > 0.0) {
            return None;
        }
        let ca = (dot(e1, e2) / (n1 * n2)).abs();
        if ca < best.0 {
            best = (ca, c);
        }
    }
    if best.0 > 1e-6 {
        return None;
    }
    let c = best.1;
    // Pick the x-neighbour so that the other neighbour lies at negative canonical y with a
    // proper rotation (e_y = e_z x e_x).
    let (mut nx, mut ny) = ((c + 1) % 3, (c + 2) % 3);
    let ex_of = |k: usize| {
        let e = hor(k, c);
        let n = norm(e);
        [e[0] / n, e[1] / n, 0.0]
    };
    let ey_of = |ex: [f64; 3]| [-ex[1], ex[0], 0.0];
    let mut ex = ex_of(nx);
    if dot(hor(ny, c), ey_of(ex)) > 0.0 {
        std::mem::swap(&mut nx, &mut ny);
        ex = ex_of(nx);
    }
    // The box must map onto an axis-aligned canonical box (rotation by a multiple of 90 deg).
    let axis_ok = ex
        .iter()
        .all(|v| v.abs() < 1e-9 || (v.abs() - 1.0).abs() < 1e-9);
    if !axis_ok {
        return None;
    }
    Some(([ex, ey_of(ex), [0.0, 0.0, 1.0]], [ny, c, nx]))
}

/// Canonical order `[A1, A2, A3]` for a general footprint: `A2` is the intact anchor for which
/// the segment from the broken anchor is a diagonal of the quadrilateral (the two others lie
/// on opposite sides of it, horizontally), else the one farthest from the broken anchor.
fn general_order(intact: &Vec3List, broken: [f64; 3]) -> [usize; 3] {
    let side = |k: usize, q: usize| {
        let (b, a, p) = (broken, intact.a[k], intact.a[q]);
        (a[0] - b[0]) * (p[1] - b[1]) - (a[1] - b[1]) * (p[0] - b[0])
    };
    let dist2 =
        |k: usize| (intact.a[k][0] - broken[0]).powi(2) + (intact.a[k][1] - broken[1]).powi(2);
    let mut corner = None;
    for k in 0..3 {
        let (o1, o2) = ((k + 1) % 3, (k + 2) % 3);
        if side(k, o1) * side(k, o2) < 0.0 {
            corner = Some(k);
            break;
        }
    }
    let k = corner.unwrap_or_else(|| {
        let mut best = 0;
        for k in 1..3 {
            if dist2(k) > dist2(best) {
                best = k;
            }
        }
        best
    });
    [(k + 1) % 3, k, (k + 2) % 3]
}
