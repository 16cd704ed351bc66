//! Input validation shared by every entry point (typed errors, never panics).

use nalgebra::DMatrixView;

use crate::error::{Input, WecError};

/// Checks that `v` has length `len` and only finite values.
pub(crate) fn vector(v: &[f64], len: usize, input: Input) -> Result<(), WecError> {
    if v.len() != len {
        return Err(WecError::SizeMismatch {
            input,
            expected: len,
            got: v.len(),
        });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(WecError::NonFinite { input, index }),
        None => Ok(()),
    }
}

/// Checks the structure matrix shape (n x m).
pub(crate) fn shape(s: &DMatrixView<'_, f64>, n: usize, m: usize) -> Result<(), WecError> {
    if s.nrows() != n || s.ncols() != m {
        return Err(WecError::SizeMismatch {
            input: Input::StructureMatrix,
            expected: n * m,
            got: s.nrows() * s.ncols(),
        });
    }
    Ok(())
}

/// Checks the structure matrix shape (n x m) and finiteness.
pub(crate) fn structure(s: &DMatrixView<'_, f64>, n: usize, m: usize) -> Result<(), WecError> {
    shape(s, n, m)?;
    for c in 0..m {
        for r in 0..n {
            if !s[(r, c)].is_finite() {
                return Err(WecError::NonFinite {
                    input: Input::StructureMatrix,
                    index: c * n + r,
                });
            }
        }
    }
    Ok(())
}

/// Checks per-cable bounds: lengths, finiteness and `tau_min <= tau_max`.
pub(crate) fn bounds(tau_min: &[f64], tau_max: &[f64], m: usize) -> Result<(), WecError> {
    vector(tau_min, m, Input::TensionMin)?;
    vector(tau_max, m, Input::TensionMax)?;
    for (cable, (&lo, &hi)) in tau_min.iter().zip(tau_max).enumerate() {
        if lo > hi {
            return Err(WecError::BoundsInverted {
                cable,
                min_n: lo,
                max_n: hi,
            });
        }
    }
    Ok(())
}

/// Checks a direction: length n, finite, nonzero.
pub(crate) fn direction(d: &[f64], n: usize) -> Result<(), WecError> {
    vector(d, n, Input::Direction)?;
    if d.iter().all(|x| *x == 0.0) {
        return Err(WecError::ZeroDirection);
    }
    Ok(())
}

/// Checks the workspace size.
pub(crate) fn size(n: usize, m: usize) -> Result<(), WecError> {
    if !(2..=crate::MAX_DOF).contains(&n) || m < n || m > crate::MAX_CABLES {
        return Err(WecError::UnsupportedSize { dof: n, cables: m });
    }
    Ok(())
}
