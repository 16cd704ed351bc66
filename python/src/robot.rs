//! `Robot`: the validated robot description (cdpr-model) with its kinematics.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{array1, array2};
use crate::errors::ConfigError as PyConfigError;
use crate::errors::ModelError as PyModelError;

/// Map a cdpr-model config error to `ConfigError(message, field_path)`.
pub(crate) fn config_err(e: &cdpr_model::ConfigError) -> PyErr {
    PyConfigError::new_err((e.to_string(), e.field_path().map(ToOwned::to_owned)))
}

/// Map a cdpr-model numeric error to `ModelError(message)`.
pub(crate) fn model_err(e: &cdpr_model::ModelError) -> PyErr {
    PyModelError::new_err(e.to_string())
}

/// A validated, immutable cable robot. Cables are numbered from 0 in config order.
#[pyclass(frozen, module = "cdpr_guard", name = "Robot")]
pub struct Robot {
    pub(crate) inner: Arc<cdpr_model::Robot>,
}

#[pymethods]
impl Robot {
    /// Read and validate a robot description (TOML file). Raises `ConfigError`.
    #[staticmethod]
    fn from_toml(path: std::path::PathBuf) -> PyResult<Self> {
        cdpr_model::Robot::from_toml_path(&path)
            .map(|r| Self { inner: Arc::new(r) })
            .map_err(|e| config_err(&e))
    }

    /// Validate a robot description given as TOML text; `origin` labels it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml_str(text: &str, origin: &str) -> PyResult<Self> {
        cdpr_model::Robot::from_toml_str(text, origin)
            .map(|r| Self { inner: Arc::new(r) })
            .map_err(|e| config_err(&e))
    }

    /// Robot name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Motion type: "planar_point_mass", "planar_rigid_body", "spatial_point_mass" or "spatial_rigid_body".
    #[getter]
    fn motion(&self) -> &'static str {
        self.inner.motion().as_str()
    }

    /// Degrees of freedom (length of a pose).
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }

    /// Number of cables m.
    #[getter]
    fn n_cables(&self) -> usize {
        self.inner.n_cables()
    }

    /// Platform mass, kg.
    #[getter]
    fn mass_kg(&self) -> f64 {
        self.inner.mass_kg()
    }

    /// Gravity in world, m/s^2, shape (3,).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.gravity_in_world_m_s2().iter().copied().collect())
    }

    /// Platform inertia in the platform frame, kg m^2, shape (3, 3).
    #[getter]
    fn inertia_kg_m2<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let i = self.inner.inertia_in_platform_kg_m2();
        let v = (0..3).flat_map(|r| (0..3).map(move |c| i[(r, c)])).collect();
        array2(py, 3, 3, v)
    }

    /// Cable anchors A_i in world, m, shape (m, 3) (z = 0 for planar robots).
    #[getter]
    fn anchors_in_world<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.inner.cables();
        let v = c.iter().flat_map(|c| c.anchor_in_world.iter().copied()).collect();
        array2(py, c.len(), 3, v)
    }

    /// Cable attachments B_i in the platform frame, m, shape (m, 3).
    #[getter]
    fn attachments_in_platform<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.inner.cables();
        let v = c.iter().flat_map(|c| c.attachment_in_platform.iter().copied()).collect();
        array2(py, c.len(), 3, v)
    }

    /// Minimum tension per cable, N, shape (m,).
    #[getter]
    fn tension_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.cables().iter().map(|c| c.tension_min_n).collect())
    }

    /// Maximum tension per cable, N, shape (m,).
    #[getter]
    fn tension_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.cables().iter().map(|c| c.tension_max_n).collect())
    }

    /// Cable names in config order.
    #[getter]
    fn cable_names(&self) -> Vec<String> {
        self.inner.cables().iter().map(|c| c.name.clone()).collect()
    }

    /// Collision box (min corner, max corner) in world, m, each shape (3,).
    #[getter]
    fn collision_box<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let b = self.inner.collision_box();
        (
            array1(py, b.min_in_world.iter().copied().collect()),
            array1(py, b.max_in_world.iter().copied().collect()),
        )
    }

    /// Safe points as a dict name -> position in world (m, shape (3,)).
    #[getter]
    fn safe_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let d = pyo3::types::PyDict::new(py);
        for p in self.inner.safe_points() {
            d.set_item(&p.name, array1(py, p.position_in_world.iter().copied().collect()))?;
        }
        Ok(d)
    }

    /// Home pose, shape (dof,).
    #[getter]
    fn home_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.home_pose().to_vec())
    }

    /// Stable hash of the validated description.
    #[getter]
    fn config_hash(&self) -> u64 {
        self.inner.config_hash()
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot(name={:?}, motion={:?}, dof={}, n_cables={})",
            self.inner.name(),
            self.inner.motion().as_str(),
            self.inner.dof(),
            self.inner.n_cables()
        )
    }
}
