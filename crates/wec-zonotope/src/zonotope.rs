//! The available wrench zonotope in H-representation by hyperplane shifting (thesis 3.5-3.11),
//! generalised to per-cable tension limits and an external wrench.
//!
//! For the unit normal `c` of the hyperplane spanned by `n - 1` independent columns `s_j` of `S`,
//! the two parallel supporting hyperplanes of `{S tau + w_ext : tau_min <= tau <= tau_max}` are
//! `c.w <= delta+` and `-c.w <= delta-` with (derived from 3.7-3.10)
//!
//! `delta+ = c.(S tau_min + w_ext) + sum_i max(0,  c.s_i) (tau_max_i - tau_min_i)`,
//! `delta- = -c.(S tau_min + w_ext) + sum_i max(0, -c.s_i) (tau_max_i - tau_min_i)`.

use cdpr_model::lp::BoundedSimplex;
use nalgebra::DMatrixView;

use crate::error::{Input, WecError};
use crate::facets::{Columns, FaceSink, enumerate, padded, with_size};
use crate::{MAX_CABLES, MAX_DOF, validate};

/// Columns whose relative distance to a face hyperplane is below this lie in the face.
pub(crate) const PLANE_TOL: f64 = 1e-9;
/// Maximum number of face pairs: C(12, 5).
pub const MAX_FACE_PAIRS: usize = 792;

/// Shape of the computed zonotope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ZonotopeStatus {
    /// `compute` has not succeeded yet.
    NotComputed,
    /// The generators span the wrench space: the H-representation is complete.
    FullDimensional,
    /// The effective generators (cables with a nonzero column and a nonzero tension range)
    /// span only `rank < n` dimensions: the zonotope is flat, the H-representation holds only
    /// the hyperplanes found (possibly none) and the WEC/margin answers use the exact LP fallback.
    Degenerate {
        /// Numerical rank of the effective generators.
        rank: usize,
    },
}

/// Number of `k`-subsets of `m` items.
pub const fn binomial(m: usize, k: usize) -> usize {
    if k > m {
        return 0;
    }
    let mut r = 1usize;
    let mut i = 0;
    while i < k {
        r = r * (m - i) / (i + 1);
        i += 1;
    }
    r
}

/// Preallocated workspace computing the H-representation `N w <= delta` (3.6) of the available
/// wrench set for a fixed size (n wrench components, m cables).
///
/// Built once with [`WrenchZonotope::new`] (the only allocating call); [`WrenchZonotope::compute`]
/// and every query after it do not allocate, lock or panic.
#[derive(Debug, Clone)]
pub struct WrenchZonotope {
    pub(crate) n: usize,
    pub(crate) m: usize,
    /// Column-major copy of S (stride n).
    pub(crate) s: [f64; MAX_DOF * MAX_CABLES],
    pub(crate) norms: [f64; MAX_CABLES],
    pub(crate) lo: [f64; MAX_CABLES],
    pub(crate) hi: [f64; MAX_CABLES],
    pub(crate) w_ext: [f64; MAX_DOF],
    pub(crate) effective: [bool; MAX_CABLES],
    pub(crate) normals: Vec<[f64; MAX_DOF]>,
    pub(crate) delta_plus: Vec<f64>,
    pub(crate) delta_minus: Vec<f64>,
    pub(crate) generators: Vec<u16>,
    coplanar: Vec<bool>,
    pub(crate) n_faces: usize,
    pub(crate) status: ZonotopeStatus,
    /// `sum_i ||s_i|| max(|tau_min_i|, |tau_max_i|) + ||w_ext||` (N): the wrench scale.
    pub(crate) scale: f64,
    pub(crate) simplex: BoundedSimplex,
}

impl WrenchZonotope {
    /// Builds a workspace for `n` wrench components (2..=6) and `m` cables (n..=12).
    /// Allocates the face storage (at most C(m, n-1) face pairs).
    pub fn new(n: usize, m: usize) -> Result<Self, WecError> {
        validate::size(n, m)?;
        let cap = binomial(m, n - 1);
        Ok(Self {
            n,
            m,
            s: [0.0; MAX_DOF * MAX_CABLES],
            norms: [0.0; MAX_CABLES],
            lo: [0.0; MAX_CABLES],
            hi: [0.0; MAX_CABLES],
            w_ext: [0.0; MAX_DOF],
            effective: [false; MAX_CABLES],
            normals: vec![[0.0; MAX_DOF]; cap],
            delta_plus: vec![0.0; cap],
            delta_minus: vec![0.0; cap],
            generators: vec![0; cap],
            coplanar: vec![false; cap],
            n_faces: 0,
            status: ZonotopeStatus::NotComputed,
            scale: 0.0,
            simplex: BoundedSimplex::new(),
        })
    }

    /// Wrench-space dimension n.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Number of cables m.
    pub fn n_cables(&self) -> usize {
        self.m
    }

    /// Status of the last [`compute`](Self::compute).
    pub fn status(&self) -> ZonotopeStatus {
        self.status
    }

    /// Computes the H-representation for structure matrix `s` (n x m, any strides), per-cable
    /// bounds `tau_min`/`tau_max` (N) and an optional external wrench `w_ext` (N, N m; gravity,
    /// payload), eqs. (3.6)-(3.11) with the offsets above. Rank-deficient (n-1)-subsets are
    /// skipped (relative volume < 1e-9), duplicate normals from coplanar generators are removed,
    /// zero-width tension ranges and zero columns are fixed contributions, not generators.
    /// Does not allocate.
    pub fn compute(
        &mut self,
        s: DMatrixView<'_, f64>,
        tau_min: &[f64],
        tau_max: &[f64],
        w_ext: Option<&[f64]>,
    ) -> Result<ZonotopeStatus, WecError> {
        self.load(s, tau_min, tau_max, w_ext)?;
        let n = self.n;
        let w = padded(self.m + 1 + n);
        let full = with_size!(n, w, N, W, self.faces::<N, W>());
        self.status = if full {
            ZonotopeStatus::FullDimensional
        } else {
            ZonotopeStatus::Degenerate {
                rank: self.effective_rank(),
            }
        };
        Ok(self.status)
    }

    /// Validates and copies the inputs (S contiguous, bounds, w_ext, norms, generators, scale).
    /// Errors in the order shape of S, non-finite S, bounds, w_ext.
    pub(crate) fn load(
        &mut self,
        s: DMatrixView<'_, f64>,
        tau_min: &[f64],
        tau_max: &[f64],
        w_ext: Option<&[f64]>,
    ) -> Result<(), WecError> {
        let (n, m) = (self.n, self.m);
        self.status = ZonotopeStatus::NotComputed;
        validate::shape(&s, n, m)?;
        for c in 0..m {
            let mut nn = 0.0;
            let col = s.column(c);
            for (r, &v) in col.as_slice().iter().enumerate() {
                if !v.is_finite() {
                    return Err(WecError::NonFinite {
                        input: Input::StructureMatrix,
                        index: c * n + r,
                    });
                }
                self.s[c * n + r] = v;
                nn += v * v;
            }
            self.norms[c] = nn.sqrt();
        }
        validate::bounds(tau_min, tau_max, m)?;
        self.w_ext = [0.0; MAX_DOF];
        if let Some(w) = w_ext {
            validate::vector(w, n, Input::ExternalWrench)?;
            self.w_ext[..n].copy_from_slice(w);
        }
        let mut scale = self.w_ext[..n].iter().map(|v| v * v).sum::<f64>().sqrt();
        for (c, (&lo, &hi)) in tau_min.iter().zip(tau_max).enumerate() {
            self.lo[c] = lo;
            self.hi[c] = hi;
            self.effective[c] = self.norms[c] > 0.0 && hi > lo;
            scale += self.norms[c] * lo.abs().max(hi.abs());
        }
        self.scale = scale.max(f64::MIN_POSITIVE);
        Ok(())
    }

    /// The carried columns for the facet enumeration: S, the zonotope centre
    /// `S (tau_min + tau_max) / 2 + w_ext` (column m), then `d` (column m + 1) or the N identity
    /// columns (m + 1 ..), and the effective generators. W must hold them.
    pub(crate) fn columns<const N: usize, const W: usize>(
        &self,
        d: Option<&[f64]>,
    ) -> Columns<N, W> {
        let m = self.m;
        let mut cols = Columns::<N, W> {
            rows: [[0.0; W]; N],
            eff: [0; MAX_CABLES],
            n_eff: 0,
            norms: self.norms,
            half: [0.0; W],
        };
        for i in 0..m {
            cols.half[i] = 0.5 * (self.hi[i] - self.lo[i]);
        }
        for (r, row) in cols.rows.iter_mut().enumerate() {
            let mut centre = self.w_ext[r];
            for j in 0..m {
                let v = self.s[j * N + r];
                row[j] = v;
                centre += v * (0.5 * (self.lo[j] + self.hi[j]));
            }
            row[m] = centre;
            match d {
                Some(d) => row[m + 1] = d[r],
                None => row[m + 1 + r] = 1.0,
            }
        }
        for c in 0..m {
            if self.effective[c] {
                cols.eff[cols.n_eff] = c;
                cols.n_eff += 1;
            }
        }
        cols
    }

    /// In-plane tolerance per column for [`PLANE_TOL`]: `PLANE_TOL |s_i|` for a generator, -1
    /// (never in plane) for a fixed contribution and the other columns.
    pub(crate) fn plane_tolerances<const W: usize>(&self) -> [f64; W] {
        let mut tol = [-1.0; W];
        for i in 0..self.m {
            if self.effective[i] {
                tol[i] = PLANE_TOL * self.norms[i];
            }
        }
        tol
    }

    /// Enumerates the (n-1)-subsets of effective generators and stores the face pairs;
    /// returns whether the generators span the whole wrench space.
    fn faces<const N: usize, const W: usize>(&mut self) -> bool {
        self.n_faces = 0;
        let cols = self.columns::<N, W>(None);
        let mut sink = HrepSink::<N, W> {
            tol: self.plane_tolerances(),
            n_eff: cols.n_eff,
            full: false,
            z: self,
        };
        enumerate(&cols, &mut sink);
        sink.full
    }

    /// Numerical rank of the effective generators (Gram-Schmidt, relative tolerance 1e-9).
    pub(crate) fn effective_rank(&self) -> usize {
        let n = self.n;
        let mut basis = [[0.0; MAX_DOF]; MAX_DOF];
        let mut rank = 0;
        for c in 0..self.m {
            if !self.effective[c] || rank == n {
                continue;
            }
            let mut v = [0.0; MAX_DOF];
            v[..n].copy_from_slice(&self.s[c * n..c * n + n]);
            for _ in 0..2 {
                for b in basis.iter().take(rank) {
                    let dot: f64 = (0..n).map(|r| b[r] * v[r]).sum();
                    for r in 0..n {
                        v[r] -= dot * b[r];
                    }
                }
            }
            let nrm = v[..n].iter().map(|x| x * x).sum::<f64>().sqrt();
            if nrm > 1e-9 * self.norms[c] {
                for r in 0..n {
                    basis[rank][r] = v[r] / nrm;
                }
                rank += 1;
            }
        }
        rank
    }

    /// Number of face pairs F; the H-representation has 2F half-spaces.
    pub fn n_face_pairs(&self) -> usize {
        self.n_faces
    }

    /// Number of half-spaces 2F of the H-representation (rows of N in 3.11).
    pub fn n_half_spaces(&self) -> usize {
        2 * self.n_faces
    }

    /// Half-space `k` (0..2F) in the layout of (3.11): rows `0..F` are `n_k . w <= delta+_k`,
    /// rows `F..2F` are `-n_k . w <= delta-_k`. Writes the unit outward normal into
    /// `normal_out[..n]` and returns `delta_k` (N), or `None` for `k >= 2F`.
    pub fn half_space(&self, k: usize, normal_out: &mut [f64]) -> Option<f64> {
        let (f, sign) = self.split_index(k)?;
        let n = self.n;
        for (o, v) in normal_out.iter_mut().zip(&self.normals[f][..n]) {
            *o = sign * v;
        }
        Some(if sign > 0.0 {
            self.delta_plus[f]
        } else {
            self.delta_minus[f]
        })
    }

    /// Cables whose columns span half-space `k` (bit i set = cable i), the (n-1)-subset of the
    /// generalised cross product (3.11).
    pub fn face_generators(&self, k: usize) -> Option<u16> {
        self.split_index(k).map(|(f, _)| self.generators[f])
    }

    pub(crate) fn split_index(&self, k: usize) -> Option<(usize, f64)> {
        if k < self.n_faces {
            Some((k, 1.0))
        } else if k < 2 * self.n_faces {
            Some((k - self.n_faces, -1.0))
        } else {
            None
        }
    }

    /// Writes N (2F x n, row-major) and delta (2F) in the layout of (3.11); returns 2F.
    /// Errors when the buffers are shorter than `2F * n` and `2F`.
    pub fn h_rep_into(&self, n_out: &mut [f64], delta_out: &mut [f64]) -> Result<usize, WecError> {
        let (n, rows) = (self.n, 2 * self.n_faces);
        if n_out.len() < rows * n {
            return Err(WecError::SizeMismatch {
                input: Input::OutputBuffer,
                expected: rows * n,
                got: n_out.len(),
            });
        }
        if delta_out.len() < rows {
            return Err(WecError::SizeMismatch {
                input: Input::OutputBuffer,
                expected: rows,
                got: delta_out.len(),
            });
        }
        for k in 0..rows {
            if let Some(d) = self.half_space(k, &mut n_out[k * n..(k + 1) * n]) {
                delta_out[k] = d;
            }
        }
        Ok(rows)
    }

    pub(crate) fn column(&self, i: usize) -> &[f64] {
        &self.s[i * self.n..(i + 1) * self.n]
    }

    pub(crate) fn require_computed(&self) -> Result<(), WecError> {
        if self.status == ZonotopeStatus::NotComputed {
            return Err(WecError::NotComputed);
        }
        Ok(())
    }
}

/// Offsets of one face pair (3.7-3.10 with per-cable limits and w_ext): with `n . w_c` of the
/// centre `w_c = S (tau_min + tau_max) / 2 + w_ext` and the spread `sum_i |n . s_i| h_i`
/// (h_i the half tension ranges), `delta+ = n . w_c + spread`, `delta- = spread - n . w_c`.
#[inline(always)]
pub(crate) fn offsets(centre: f64, spread: f64) -> (f64, f64) {
    (centre + spread, spread - centre)
}

/// Number of generators within the plane tolerance (`|c_i| <= tol_i scale`; `tol_i < 0` for
/// the fixed contributions and the other columns), `c` scaled by `scale` (> 0).
#[inline]
pub(crate) fn in_plane<const W: usize>(c: &[f64; W], tol: &[f64; W], scale: f64) -> usize {
    let mut k = 0;
    for j in 0..W {
        k += usize::from(c[j].abs() <= tol[j] * scale);
    }
    k
}

/// Stores every face pair into the zonotope, removing duplicate normals of coplanar generators.
struct HrepSink<'a, const N: usize, const W: usize> {
    z: &'a mut WrenchZonotope,
    tol: [f64; W],
    n_eff: usize,
    full: bool,
}

impl<const N: usize, const W: usize> FaceSink<W> for HrepSink<'_, N, W> {
    #[inline]
    fn face(&mut self, c: &[f64; W], spread: f64, gg: f64, mask: u16) {
        let z = &mut *self.z;
        let m = z.m;
        let inv = 1.0 / gg.sqrt();
        let c = c.map(|v| v * inv);
        let (dp, dm) = offsets(c[m], spread * inv);
        let inplane = in_plane(&c, &self.tol, 1.0);
        // the N - 1 spanning generators are in the plane; any other generator is either
        // coplanar (a duplicate normal elsewhere) or off the plane (the set is full-dimensional)
        self.full |= inplane < self.n_eff;
        let copl = inplane > N - 1;
        let nrm = &c[m + 1..m + 1 + N];
        if copl {
            for f in 0..z.n_faces {
                if z.coplanar[f] {
                    let dot: f64 = (0..N).map(|r| z.normals[f][r] * nrm[r]).sum();
                    if dot.abs() >= 1.0 - 1e-12 {
                        return;
                    }
                }
            }
        }
        let f = z.n_faces;
        if f < z.normals.len() {
            z.normals[f][..N].copy_from_slice(nrm);
            z.delta_plus[f] = dp;
            z.delta_minus[f] = dm;
            z.generators[f] = mask;
            z.coplanar[f] = copl;
            z.n_faces += 1;
        }
    }
}
