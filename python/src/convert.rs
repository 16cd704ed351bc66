//! numpy <-> Rust conversion with shape, dtype, order and finiteness checks.
//!
//! Accepted inputs: a `float64` numpy array in C or Fortran order, a Python float/int
//! (for scalars and broadcastable vectors), or a list/tuple that numpy turns into float64.
//! Any other dtype (int arrays, float32, object) is a `DtypeError`: silent casts hide bugs.
//! Every error names the argument and the expected shape.

use nalgebra::DMatrix;
use numpy::ndarray::Array2;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyUntypedArray};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyTuple};

use crate::errors::{ArgKind, arg_err};

/// A float64 array read from Python: shape and data in row-major (C) order.
struct Dense {
    shape: Vec<usize>,
    /// Elements in C order (row-major), whatever the memory order of the source.
    data: Vec<f64>,
}

fn shape_str(shape: &[usize]) -> String {
    let parts: Vec<String> = shape.iter().map(ToString::to_string).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

fn dense(obj: &Bound<'_, PyAny>, name: &str, expected: &str) -> PyResult<Dense> {
    let py = obj.py();
    if obj.is_instance_of::<PyBool>() {
        return Err(arg_err(ArgKind::Dtype, name, expected, "bool"));
    }
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        let v: f64 = obj.extract()?;
        return Ok(Dense {
            shape: vec![],
            data: vec![v],
        });
    }
    let arr: Bound<'_, PyAny> = if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>()
    {
        let np = py.import("numpy")?;
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("dtype", np.getattr("float64")?)?;
        np.call_method("asarray", (obj,), Some(&kwargs))
            .map_err(|e| {
                arg_err(
                    ArgKind::Dtype,
                    name,
                    expected,
                    &format!("a sequence numpy cannot turn into float64 ({e})"),
                )
            })?
    } else {
        obj.clone()
    };
    let Ok(untyped) = arr.cast::<PyUntypedArray>() else {
        let tname = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default();
        return Err(arg_err(
            ArgKind::Dtype,
            name,
            expected,
            &format!("object of type {tname}"),
        ));
    };
    let Ok(typed) = untyped.cast::<PyArrayDyn<f64>>() else {
        let dt = untyped
            .dtype()
            .str()
            .map(|s| s.to_string())
            .unwrap_or_default();
        return Err(arg_err(
            ArgKind::Dtype,
            name,
            &format!("{expected} of dtype float64"),
            &format!("dtype {dt}"),
        ));
    };
    if !(typed.is_c_contiguous() || typed.is_fortran_contiguous()) {
        return Err(arg_err(
            ArgKind::Dtype,
            name,
            &format!("{expected} in C or Fortran order"),
            "a non-contiguous array (use numpy.ascontiguousarray)",
        ));
    }
    let shape = typed.shape().to_vec();
    // `to_vec` copies the contiguous memory (no borrow tracking: we never hold a view).
    let raw = typed.to_vec().map_err(|e| {
        arg_err(
            ArgKind::Dtype,
            name,
            expected,
            &format!("an array that cannot be read ({e})"),
        )
    })?;
    let data = if shape.len() == 2 && !typed.is_c_contiguous() {
        // Fortran order: element (i, j) sits at i + j * rows; re-lay it row-major.
        let (r, c) = (shape[0], shape[1]);
        (0..r * c).map(|k| raw[(k % c) * r + k / c]).collect()
    } else if shape.len() > 2 && !typed.is_c_contiguous() {
        return Err(arg_err(
            ArgKind::Shape,
            name,
            expected,
            &format!("shape {}", shape_str(&shape)),
        ));
    } else {
        raw
    };
    Ok(Dense { shape, data })
}

fn check_finite(d: &Dense, name: &str, expected: &str) -> PyResult<()> {
    if let Some(i) = d.data.iter().position(|v| !v.is_finite()) {
        return Err(arg_err(
            ArgKind::NonFinite,
            name,
            &format!("{expected} of finite numbers"),
            &format!("{} at flat index {i}", d.data[i]),
        ));
    }
    Ok(())
}

/// A finite float.
pub(crate) fn scalar(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let d = dense(obj, name, "a float")?;
    if !d.shape.is_empty() {
        return Err(arg_err(
            ArgKind::Shape,
            name,
            "a float",
            &format!("an array of shape {}", shape_str(&d.shape)),
        ));
    }
    check_finite(&d, name, "a float")?;
    Ok(d.data[0])
}

/// A finite 1-D vector; `len = Some(n)` requires exactly `n` elements.
pub(crate) fn vector(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let expected = match len {
        Some(n) => format!("shape ({n},)"),
        None => "a 1-D array".to_owned(),
    };
    let d = dense(obj, name, &expected)?;
    let ok = d.shape.len() == 1 && len.is_none_or(|n| d.shape[0] == n);
    if !ok {
        return Err(arg_err(
            ArgKind::Shape,
            name,
            &expected,
            &format!("shape {}", shape_str(&d.shape)),
        ));
    }
    check_finite(&d, name, &expected)?;
    Ok(d.data)
}

/// A finite scalar broadcast to `len` elements, or a vector of exactly `len` elements.
pub(crate) fn scalar_or_vector(
    obj: &Bound<'_, PyAny>,
    name: &str,
    len: usize,
) -> PyResult<Vec<f64>> {
    let expected = format!("a float or shape ({len},)");
    let d = dense(obj, name, &expected)?;
    check_finite(&d, name, &expected)?;
    match d.shape.as_slice() {
        [] => Ok(vec![d.data[0]; len]),
        [n] if *n == len => Ok(d.data),
        _ => Err(arg_err(
            ArgKind::Shape,
            name,
            &expected,
            &format!("shape {}", shape_str(&d.shape)),
        )),
    }
}

/// A finite 1-D vector or a 2-D batch of row vectors of `cols` elements each.
/// Returns (rows, data in C order, was_batched).
pub(crate) fn rows(
    obj: &Bound<'_, PyAny>,
    name: &str,
    cols: usize,
) -> PyResult<(usize, Vec<f64>, bool)> {
    let expected = format!("shape ({cols},) or (k, {cols})");
    let d = dense(obj, name, &expected)?;
    check_finite(&d, name, &expected)?;
    match d.shape.as_slice() {
        [n] if *n == cols => Ok((1, d.data, false)),
        [k, n] if *n == cols => Ok((*k, d.data, true)),
        _ => Err(arg_err(
            ArgKind::Shape,
            name,
            &expected,
            &format!("shape {}", shape_str(&d.shape)),
        )),
    }
}

/// A finite 2-D matrix with optional required rows/cols, as a column-major `DMatrix`.
pub(crate) fn matrix(
    obj: &Bound<'_, PyAny>,
    name: &str,
    nrows: Option<usize>,
    ncols: Option<usize>,
) -> PyResult<DMatrix<f64>> {
    let dim = |o: Option<usize>, s: &str| o.map_or_else(|| s.to_owned(), |n| n.to_string());
    let expected = format!("shape ({}, {})", dim(nrows, "n"), dim(ncols, "m"));
    let d = dense(obj, name, &expected)?;
    let ok = d.shape.len() == 2
        && nrows.is_none_or(|r| d.shape[0] == r)
        && ncols.is_none_or(|c| d.shape[1] == c);
    if !ok {
        return Err(arg_err(
            ArgKind::Shape,
            name,
            &expected,
            &format!("shape {}", shape_str(&d.shape)),
        ));
    }
    check_finite(&d, name, &expected)?;
    Ok(DMatrix::from_row_slice(d.shape[0], d.shape[1], &d.data))
}

/// A 1-D float64 numpy array.
pub(crate) fn array1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// A 2-D float64 numpy array (C order) from row-major data.
pub(crate) fn array2<'py>(
    py: Python<'py>,
    nrows: usize,
    ncols: usize,
    row_major: Vec<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = Array2::from_shape_vec((nrows, ncols), row_major)
        .map_err(|e| crate::errors::InternalError::new_err(format!("array2 shape: {e}")))?;
    Ok(PyArray2::from_owned_array(py, a))
}
