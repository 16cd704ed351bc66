//! `Robot`: the validated robot description (cdpr-model) with its kinematics.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use cdpr_model::fk::{FkStatus, LmSolver, closed_form_fk};
use cdpr_model::kinematics::{IkStatus, Kinematics};

use crate::convert::{array1, array2, rows, vector};
use crate::errors::ConfigError as PyConfigError;
use crate::errors::ModelError as PyModelError;
use crate::errors::{ArgKind, arg_err};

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
    #[allow(clippy::needless_pass_by_value)] // pyo3 extracts `os.PathLike` into an owned PathBuf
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
        array1(
            py,
            self.inner.gravity_in_world_m_s2().iter().copied().collect(),
        )
    }

    /// Platform inertia in the platform frame, kg m^2, shape (3, 3).
    #[getter]
    fn inertia_kg_m2<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let i = self.inner.inertia_in_platform_kg_m2();
        let v = (0..3)
            .flat_map(|r| (0..3).map(move |c| i[(r, c)]))
            .collect();
        array2(py, 3, 3, v)
    }

    /// Cable anchors A_i in world, m, shape (m, 3) (z = 0 for planar robots).
    #[getter]
    fn anchors_in_world<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.inner.cables();
        let v = c
            .iter()
            .flat_map(|c| c.anchor_in_world.iter().copied())
            .collect();
        array2(py, c.len(), 3, v)
    }

    /// Cable attachments B_i in the platform frame, m, shape (m, 3).
    #[getter]
    fn attachments_in_platform<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.inner.cables();
        let v = c
            .iter()
            .flat_map(|c| c.attachment_in_platform.iter().copied())
            .collect();
        array2(py, c.len(), 3, v)
    }

    /// Minimum tension per cable, N, shape (m,).
    #[getter]
    fn tension_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(
            py,
            self.inner
                .cables()
                .iter()
                .map(|c| c.tension_min_n)
                .collect(),
        )
    }

    /// Maximum tension per cable, N, shape (m,).
    #[getter]
    fn tension_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(
            py,
            self.inner
                .cables()
                .iter()
                .map(|c| c.tension_max_n)
                .collect(),
        )
    }

    /// Cable names in config order.
    #[getter]
    fn cable_names(&self) -> Vec<String> {
        self.inner.cables().iter().map(|c| c.name.clone()).collect()
    }

    /// What holds each cable's far end, in config order: `"winch"` or `"counterweight"` (a
    /// constant-tension hanging mass: no winch, no encoder; its entry of a tension command is
    /// ignored by `simulate`).
    #[getter]
    fn cable_kinds(&self) -> Vec<&'static str> {
        self.inner
            .cables()
            .iter()
            .map(|c| c.kind.as_str())
            .collect()
    }

    /// The hanging mass of each counterweight cable, kg, keyed by cable index (winch cables
    /// are absent).
    #[getter]
    fn counterweight_masses_kg(&self) -> std::collections::BTreeMap<usize, f64> {
        self.inner
            .cables()
            .iter()
            .enumerate()
            .filter_map(|(i, c)| match c.kind {
                cdpr_model::CableKind::Counterweight { mass_kg } => Some((i, mass_kg)),
                _ => None,
            })
            .collect()
    }

    /// Collision box (min corner, max corner) in world, m, each shape (3,).
    #[getter]
    fn collision_box<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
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
            d.set_item(
                &p.name,
                array1(py, p.position_in_world.iter().copied().collect()),
            )?;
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

    /// Inverse kinematics at `pose` (shape (dof,)): cable lengths (m, shape (m,)), unit
    /// vectors u_i from the attachment towards the anchor (world, shape (m, 3)), the
    /// structure matrix S (shape (dof, m), thesis 2.8) and the status ("regular" or
    /// "zero_length").
    fn inverse_kinematics<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let x = vector(pose, "pose", Some(self.inner.dof()))?;
        let mut k = Kinematics::new(&self.inner);
        let status = k.update(&x).map_err(|e| model_err(&e))?;
        let m = self.inner.n_cables();
        let d = pyo3::types::PyDict::new(py);
        d.set_item("lengths", array1(py, k.lengths_m().to_vec()))?;
        let u: Vec<f64> = k
            .unit_vectors()
            .iter()
            .flat_map(|u| u.iter().copied())
            .collect();
        d.set_item("unit_vectors", array2(py, m, 3, u)?)?;
        d.set_item(
            "structure_matrix",
            matrix_view_to_py(py, &k.structure_matrix())?,
        )?;
        let (st, cable) = match status {
            IkStatus::Regular => ("regular", None),
            IkStatus::ZeroLength { cable } => ("zero_length", Some(cable)),
            _ => ("unknown", None),
        };
        d.set_item("status", st)?;
        d.set_item("zero_length_cable", cable)?;
        Ok(d)
    }

    /// Cable lengths at `pose`, m, shape (m,) (a (k, dof) batch gives (k, m)).
    fn cable_lengths<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.inner.dof();
        let m = self.inner.n_cables();
        let (k, xs, batched) = rows(pose, "pose", n)?;
        let mut kin = Kinematics::new(&self.inner);
        let mut out = Vec::with_capacity(k * m);
        for x in xs.chunks(n) {
            kin.update(x).map_err(|e| model_err(&e))?;
            out.extend_from_slice(kin.lengths_m());
        }
        if batched {
            Ok(array2(py, k, m, out)?.into_any())
        } else {
            Ok(array1(py, out).into_any())
        }
    }

    /// Structure matrix S at `pose` (shape (dof, m); thesis 2.8): wrench = S @ tensions.
    fn structure_matrix<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = vector(pose, "pose", Some(self.inner.dof()))?;
        let mut k = Kinematics::new(&self.inner);
        k.update(&x).map_err(|e| model_err(&e))?;
        matrix_view_to_py(py, &k.structure_matrix())
    }

    /// Forward kinematics from cable lengths (m, shape (m,)): `(pose, status)`.
    /// `cables` selects the cables used (default all); point masses with exactly dof
    /// cables use the closed form (thesis 2.1.1), otherwise Levenberg-Marquardt least
    /// squares from `hint` (default the home pose). Status: "solved", "ambiguous",
    /// "outside_box", "unreachable", "degenerate", "unsupported", "not_converged".
    #[pyo3(signature = (lengths, cables = None, hint = None))]
    fn forward_kinematics<'py>(
        &self,
        py: Python<'py>,
        lengths: &Bound<'py, PyAny>,
        cables: Option<Vec<usize>>,
        hint: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, &'static str)> {
        let r = &self.inner;
        let (n, m) = (r.dof(), r.n_cables());
        let l = vector(lengths, "lengths", Some(m))?;
        let sel = cables.unwrap_or_else(|| (0..m).collect());
        if let Some(&bad) = sel.iter().find(|&&c| c >= m) {
            return Err(arg_err(
                ArgKind::Value,
                "cables",
                &format!("cable indices < {m}"),
                &bad.to_string(),
            ));
        }
        let x0 = match hint {
            Some(h) => vector(h, "hint", Some(n))?,
            None => r.home_pose().to_vec(),
        };
        if !r.motion().is_rigid() && sel.len() == n {
            let mut h = nalgebra::Vector3::zeros();
            for (k, v) in x0.iter().enumerate() {
                h[k] = *v;
            }
            let out = closed_form_fk(r, &sel, &l, Some(&h));
            let p = out.position_in_world;
            return Ok((
                array1(py, p.iter().take(n).copied().collect()),
                fk_status(out.status),
            ));
        }
        let active = sel.iter().fold(0u16, |a, &c| a | (1u16 << c));
        let mut x = vec![0.0; n];
        let rep = LmSolver::new(r)
            .solve(&l, active, &x0, &mut x)
            .map_err(|e| model_err(&e))?;
        Ok((array1(py, x), fk_status(rep.status)))
    }

    /// Simulate the robot (cdpr-model simulator: elastic unilateral cables, winches, RK4 with
    /// step `dt`) from `pose`, `twist` for `duration` s. Once per `control_period` the
    /// commanded tensions (N, shape (m,)) come from `controller(t, pose, twist)` if given, else
    /// the constant `tensions`, else the initial (static-equilibrium) tensions; they are turned
    /// into motor torques by the winch model; a counterweight cable's entry is replaced by its
    /// constant tension m3 |g| (it has no winch). `cut_cables` are cut at t = 0 (a counterweight
    /// cut is its release). Returns a dict of
    /// arrays, one row per control cycle: t (k,), pose (k, dof), twist (k, dof), tension (true
    /// tensions, (k, m)), commanded ((k, m)).
    #[pyo3(signature = (pose, twist, duration, controller = None, tensions = None, dt = 1e-4, control_period = 1e-3, cut_cables = None, initial_tensions = None))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
        duration: f64,
        controller: Option<&Bound<'py, PyAny>>,
        tensions: Option<&Bound<'py, PyAny>>,
        dt: f64,
        control_period: f64,
        cut_cables: Option<Vec<usize>>,
        initial_tensions: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let r = &*self.inner;
        let (n, m) = (r.dof(), r.n_cables());
        let x0 = vector(pose, "pose", Some(n))?;
        let xi0 = vector(twist, "twist", Some(n))?;
        let init = match initial_tensions {
            Some(t) => crate::convert::scalar_or_vector(t, "initial_tensions", m)?,
            None => crate::sim::hold_tensions(r, &x0)?,
        };
        let constant = match tensions {
            Some(t) => crate::convert::scalar_or_vector(t, "tensions", m)?,
            None => init.clone(),
        };
        let cut = cut_cables.unwrap_or_default();
        let timing = crate::sim::Timing {
            duration_s: duration,
            dt_s: dt,
            control_period_s: control_period,
        };
        let trace = match controller {
            Some(f) => {
                crate::sim::closed_loop(r, &x0, &xi0, timing, &cut, &init, |t, x, xi, out| {
                    let ret = f.call1((t, array1(py, x.to_vec()), array1(py, xi.to_vec())))?;
                    let v = crate::convert::scalar_or_vector(&ret, "controller return value", m)?;
                    out.copy_from_slice(&v);
                    Ok(None)
                })?
            }
            None => {
                let c = constant.clone();
                py.detach(|| {
                    crate::sim::closed_loop(r, &x0, &xi0, timing, &cut, &init, |_, _, _, out| {
                        out.copy_from_slice(&c);
                        Ok(None)
                    })
                })?
            }
        };
        trace.to_dict(py, n, m)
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

pub(crate) fn fk_status(s: FkStatus) -> &'static str {
    match s {
        FkStatus::Solved => "solved",
        FkStatus::Ambiguous => "ambiguous",
        FkStatus::OutsideBox => "outside_box",
        FkStatus::Unreachable => "unreachable",
        FkStatus::Degenerate => "degenerate",
        FkStatus::Unsupported => "unsupported",
        FkStatus::NotConverged => "not_converged",
        _ => "unknown",
    }
}

/// A (possibly strided) nalgebra view as a C-order numpy array.
pub(crate) fn matrix_view_to_py<'py>(
    py: Python<'py>,
    m: &nalgebra::DMatrixView<'_, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (r, c) = m.shape();
    let v = (0..r)
        .flat_map(|i| (0..c).map(move |j| m[(i, j)]))
        .collect();
    array2(py, r, c, v)
}
