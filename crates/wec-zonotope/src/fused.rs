//! The WEC along one direction fused into the facet enumeration (thesis 3.12-3.17 without
//! storing the H-representation): every face pair found by `facets` updates
//! `lambda_max = min_{n.d > 0} delta / (n.d)` and `lambda_min = max_{n.d < 0} ...` on the spot
//! (`n . d` and `n . centre` come out of the enumeration as carried columns, 5 flops each), and
//! the tension configurations are recovered on the arg-min / arg-max face only.

use nalgebra::DMatrixView;

use crate::error::{Input, WecError};
use crate::facets::{FaceSink, enumerate, padded, with_size};
use crate::wec::{TensionStatus, WecResult, WecStatus};
use crate::zonotope::{WrenchZonotope, ZonotopeStatus, in_plane, offsets};
use crate::{MAX_CABLES, validate};

/// The active face of one extreme: spanning generators and `p[i] = n_out . s_i`.
#[derive(Clone, Copy)]
struct Active {
    mask: u16,
    p: [f64; MAX_CABLES],
}

/// Running WEC over the face pairs.
struct WecSink<const W: usize> {
    m: usize,
    tol: [f64; W],
    n_eff: usize,
    /// `1e-12 |d|`: faces with `|n . d|` below it are parallel to d.
    par_tol: f64,
    /// `1e-12` times the wrench scale: slab test of the parallel faces.
    atol: f64,
    lambda_lo: f64,
    lambda_up: f64,
    miss: bool,
    full: bool,
    at_max: Option<Active>,
    at_min: Option<Active>,
}

impl<const W: usize> WecSink<W> {
    /// The active face from the scaled `c` (`sign / |g|` gives the outward unit normal).
    #[inline]
    fn active(c: &[f64; W], m: usize, mask: u16, sign_over_norm: f64) -> Option<Active> {
        let mut p = [0.0; MAX_CABLES];
        for (pi, &ci) in p[..m].iter_mut().zip(&c[..m]) {
            *pi = sign_over_norm * ci;
        }
        Some(Active { mask, p })
    }
}

impl<const W: usize> FaceSink<W> for WecSink<W> {
    /// `c` and `spread` are scaled by `|g| = sqrt(gg)`; the ratios `delta / t` are scale free
    /// and the tolerance tests compare squares, so no square root is taken per face.
    #[inline(always)]
    fn face(&mut self, c: &[f64; W], spread: f64, gg: f64, mask: u16) {
        let m = self.m;
        let (dp, dm) = offsets(c[m], spread);
        if !self.full {
            self.full = in_plane(c, &self.tol, gg.sqrt()) < self.n_eff;
        }
        let t = c[m + 1];
        if t * t <= self.par_tol * self.par_tol * gg {
            let a2 = self.atol * self.atol * gg;
            self.miss |= (dp < 0.0 && dp * dp > a2) || (dm < 0.0 && dm * dm > a2);
            return;
        }
        // candidates dp / t and -dm / t, compared without dividing (t != 0; the bounds start
        // at -inf / +inf, whose products with t keep the comparisons valid)
        if t > 0.0 {
            if dp < self.lambda_up * t {
                self.lambda_up = dp / t;
                self.at_max = Self::active(c, m, mask, 1.0 / gg.sqrt());
            }
            if -dm > self.lambda_lo * t {
                self.lambda_lo = -dm / t;
                self.at_min = Self::active(c, m, mask, -1.0 / gg.sqrt());
            }
        } else {
            if dp < self.lambda_lo * t {
                self.lambda_lo = dp / t;
                self.at_min = Self::active(c, m, mask, 1.0 / gg.sqrt());
            }
            if -dm > self.lambda_up * t {
                self.lambda_up = -dm / t;
                self.at_max = Self::active(c, m, mask, -1.0 / gg.sqrt());
            }
        }
    }
}

impl WrenchZonotope {
    /// WEC along `d` with the tensions at both extremes, fused into the facet enumeration:
    /// the same answer as [`compute`](Self::compute) + [`wec_with_tensions`](Self::wec_with_tensions)
    /// without storing the H-representation (afterwards the workspace holds none: `status()` is
    /// `NotComputed`; the result's `zonotope` field tells the shape, the face indices are `None`).
    /// Does not allocate.
    #[allow(clippy::too_many_arguments)]
    pub fn wec_fused(
        &mut self,
        s: DMatrixView<'_, f64>,
        tau_min: &[f64],
        tau_max: &[f64],
        w_ext: Option<&[f64]>,
        d: &[f64],
        tau_at_max: &mut [f64],
        tau_at_min: &mut [f64],
    ) -> Result<WecResult, WecError> {
        let m = self.m;
        for buf in [&*tau_at_max, &*tau_at_min] {
            if buf.len() != m {
                return Err(WecError::SizeMismatch {
                    input: Input::OutputBuffer,
                    expected: m,
                    got: buf.len(),
                });
            }
        }
        self.load(s, tau_min, tau_max, w_ext)?;
        validate::direction(d, self.n)?;
        self.n_faces = 0;
        let w = padded(m + 2);
        let res = with_size!(
            self.n,
            w,
            N,
            W,
            self.fused::<N, W>(d, tau_at_max, tau_at_min)
        );
        self.status = ZonotopeStatus::NotComputed;
        Ok(res)
    }

    fn fused<const N: usize, const W: usize>(
        &mut self,
        d: &[f64],
        tau_at_max: &mut [f64],
        tau_at_min: &mut [f64],
    ) -> WecResult {
        let m = self.m;
        let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let cols = self.columns::<N, W>(Some(d));
        let mut sink = WecSink::<W> {
            m,
            tol: self.plane_tolerances(),
            n_eff: cols.n_eff,
            par_tol: 1e-12 * dn,
            atol: 1e-12 * self.scale,
            lambda_lo: f64::NEG_INFINITY,
            lambda_up: f64::INFINITY,
            miss: false,
            full: false,
            at_max: None,
            at_min: None,
        };
        enumerate(&cols, &mut sink);
        let WecSink {
            lambda_lo: mut lo,
            lambda_up: mut up,
            miss,
            full,
            at_max,
            at_min,
            ..
        } = sink;
        if !full {
            // flat zonotope: the exact LP (3.2) on the bounded simplex, as `wec` does
            self.status = ZonotopeStatus::Degenerate {
                rank: self.effective_rank(),
            };
            let (mut a, mut b) = ([0.0; MAX_CABLES], [0.0; MAX_CABLES]);
            let hi = self.lp_extreme(d, 1.0, &mut a);
            let lo = match hi {
                Some(_) => self.lp_extreme(d, -1.0, &mut b),
                None => None,
            };
            let mut res = self.finish(lo.zip(hi), None, None);
            res.tensions = if res.status == WecStatus::Infeasible {
                TensionStatus::NotFound
            } else {
                tau_at_max.copy_from_slice(&a[..m]);
                tau_at_min.copy_from_slice(&b[..m]);
                TensionStatus::Found
            };
            return res;
        }
        self.status = ZonotopeStatus::FullDimensional;
        let wtol = 1e-10 * self.scale / dn;
        if miss || !(lo <= up + wtol) {
            let mut res = self.finish(None, None, None);
            res.tensions = TensionStatus::NotFound;
            return res;
        }
        if lo > up {
            let mid = 0.5 * (lo + up);
            lo = mid;
            up = mid;
        }
        let mut res = self.finish(Some((lo, up)), None, None);
        let mut ok = true;
        let mut tau = [0.0; MAX_CABLES];
        for (lambda, face, out) in [
            (res.lambda_max, at_max, &mut *tau_at_max),
            (res.lambda_min, at_min, &mut *tau_at_min),
        ] {
            let found = match face {
                Some(f) => self.tensions_on_face(&f.p, f.mask, lambda, d, &mut tau),
                None => false,
            } || self.fixed_lambda_tensions(lambda, d, &mut tau);
            ok &= found;
            out.copy_from_slice(&tau[..m]);
        }
        res.tensions = if ok {
            TensionStatus::Found
        } else {
            TensionStatus::NotFound
        };
        res
    }
}
