//! Off-line residual static workspace of one failed cable: the table of poses at which the
//! remaining cables can hold the platform still (thesis 4.2.1 generalised to rigid bodies), for
//! the hold after a cut (issue 15).
//!
//! Grid: positions of the platform reference point (the centre of mass: `cdpr_model` gives the
//! attachments relative to it) over the robot's collision box (world frame, m) with spacing
//! [`ResidualTableSettings::step_m`] on every translational axis, times a small set of
//! orientations: the home orientation plus, for each tilt angle `t` of
//! [`ResidualTableSettings::tilts_rad`], the home orientation rotated by `+-t` about the world x
//! and the world y axes (spatial rigid bodies: 4 per tilt) or `phi_home +- t` (planar rigid
//! bodies: 2 per tilt). Point masses have no orientation (no tilts allowed).
//!
//! At each pose the static wrench of the platform is gravity, `w_ext = [m g; 0]` (world frame,
//! N and N m; the moment is zero because the attachments are given relative to the centre of
//! mass, `cdpr_model::Cable::attachment_in_platform`). With the failed cable's column removed
//! from the structure matrix and the degraded tension bounds
//! `[tau_min + margin, tau_max - margin]` (N) of the remaining cables:
//! - static feasibility is decided by the facet-walk WEC ([`DirectWec`], exact simplex
//!   fallback) along the gravity direction: the pose holds when `lambda = 0` lies in the WEC
//!   range, i.e. `S_r tau + w_ext = 0` has a solution in bounds;
//! - the margin is the capacity margin of the one capacity-margin implementation,
//!   [`WrenchZonotope::capacity_margin_subspace`], measured on the force components with the
//!   moment held (N: the smallest force, in any direction, the remaining cables can add to
//!   the static load without leaving their bounds, at zero extra moment).
//!
//! A pose is an entry when both agree it is feasible (the walk says `Feasible` and the margin is
//! `>= 0`; a flat zonotope that is exertable is kept with margin 0). Disagreements (only possible
//! at the boundary, within round-off) are counted in [`ResidualTable::disagreements`] and
//! rejected.
//!
//! The table is stamped with the robot's `config_hash()`, its cable count, the failed cable, the
//! grid parameters and [`RESIDUAL_TABLE_FORMAT`]; [`ResidualTable::load`] verifies the stamp and
//! returns a typed [`ResidualTableError`] for a stale or foreign table, never a silent accept.
//! Off-line: allocates, runs in parallel (rayon).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use cdpr_model::kinematics::{IkStatus, Kinematics};
use cdpr_model::rotation::{rotation_from_vector, vector_from_rotation};
use cdpr_model::{MotionType, Robot};
use nalgebra::{DMatrixView, Rotation3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::direct::DirectWec;
use crate::error::WecError;
use crate::margin::MarginStatus;
use crate::wec::WecStatus;
use crate::zonotope::WrenchZonotope;
use crate::{MAX_CABLES, MAX_DOF, WecSolver};

/// Format version of the JSON file written by [`ResidualTable::save`].
pub const RESIDUAL_TABLE_FORMAT: u32 = 1;

/// Largest number of grid poses (positions x orientations) one table may evaluate.
pub const MAX_GRID_POSES: usize = 20_000_000;

/// Errors of building, saving and loading residual tables. Each says what and where.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ResidualTableError {
    /// A build setting is invalid.
    #[error("residual table setting `{setting}`: {rule}")]
    Setting {
        /// Which setting.
        setting: &'static str,
        /// What is wrong.
        rule: String,
    },
    /// The failed cable does not exist.
    #[error("failed cable {cable} out of range: the robot has {n_cables} cables")]
    CableIndex {
        /// Requested cable (from 0).
        cable: usize,
        /// Cables of the robot.
        n_cables: usize,
    },
    /// Fewer cables than degrees of freedom remain: no static hold exists.
    #[error(
        "after a cut of one of its {n_cables} cables the robot keeps {remaining}, fewer than \
         its {dof} DOF: there is no residual static workspace"
    )]
    TooFewCables {
        /// Cables of the robot.
        n_cables: usize,
        /// Cables left.
        remaining: usize,
        /// Degrees of freedom.
        dof: usize,
    },
    /// Reading or writing a file failed.
    #[error("{action} {path}: {source}")]
    Io {
        /// `read` or `write`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not JSON or not a residual table of this format.
    #[error("{path}: not a residual table: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: serde_json::Error,
    },
    /// The file has another format version (or none).
    #[error(
        "{path}: residual table format {found:?}, this build reads format {expected} \
         (rebuild it with `cdpr-guard-tools residual-table`)"
    )]
    Format {
        /// The file.
        path: PathBuf,
        /// The format found (`None`: no `format` field).
        found: Option<u64>,
        /// [`RESIDUAL_TABLE_FORMAT`].
        expected: u32,
    },
    /// The table was computed for a robot with another number of cables.
    #[error(
        "{path}: stale residual table: computed for {table} cables, the robot has {robot} \
         (rebuild it with `cdpr-guard-tools residual-table`)"
    )]
    CableCount {
        /// The file.
        path: PathBuf,
        /// Cables in the table's stamp.
        table: usize,
        /// Cables of the robot.
        robot: usize,
    },
    /// The table was computed for another robot description.
    #[error(
        "{path}: stale residual table: computed for config hash {table:016x}, the robot's is \
         {robot:016x} (the robot file changed; rebuild it with `cdpr-guard-tools residual-table`)"
    )]
    StaleHash {
        /// The file.
        path: PathBuf,
        /// Hash in the table's stamp.
        table: u64,
        /// `Robot::config_hash()`.
        robot: u64,
    },
    /// The table is for another failed cable.
    #[error("{path}: residual table of cable {table}, expected cable {expected}")]
    WrongCable {
        /// The file.
        path: PathBuf,
        /// Failed cable in the table's stamp.
        table: usize,
        /// The cable it was loaded for.
        expected: usize,
    },
    /// The table's content is inconsistent with its stamp.
    #[error("{path}: malformed residual table: {what}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// The WEC workspace rejected the sizes.
    #[error(transparent)]
    Wec(#[from] WecError),
}

/// Build parameters of a residual table (no geometry default: the caller chooses the step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualTableSettings {
    /// Grid spacing on every translational axis, m (> 0). The grid is centred in the collision
    /// box: `k = floor(span / step) + 1` values per axis, `step` apart.
    pub step_m: f64,
    /// Tilt angles, rad (each in (0, pi)); see the module doc for the orientations they give.
    /// Must be empty for point masses.
    pub tilts_rad: Vec<f64>,
    /// Tension margin kept from both bounds of every remaining cable, N (>= 0): the degraded
    /// bounds are `[tau_min + margin, tau_max - margin]`.
    pub tension_margin_n: f64,
}

/// One pose at which the remaining cables hold the platform.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoldEntry {
    /// Pose (length DOF, `cdpr_model::MotionType` convention: world frame, m and rad).
    pub pose: Vec<f64>,
    /// Force capacity margin there, N (>= 0).
    pub margin_n: f64,
}

/// The residual static workspace of one failed cable (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualTable {
    /// [`RESIDUAL_TABLE_FORMAT`].
    pub format: u32,
    /// Robot name (informative; the stamp is `config_hash`).
    pub robot_name: String,
    /// `Robot::config_hash()` of the robot the table was computed for.
    pub config_hash: u64,
    /// Cables of that robot.
    pub n_cables: usize,
    /// Degrees of freedom of that robot.
    pub dof: usize,
    /// The failed cable (from 0, config order).
    pub failed_cable: usize,
    /// The build parameters.
    pub settings: ResidualTableSettings,
    /// First grid position per axis (world, m; unused axes 0).
    pub grid_origin_in_world_m: [f64; 3],
    /// Grid values per axis (1 for unused axes).
    pub grid_counts: [usize; 3],
    /// The orientations evaluated at each position (rotation vector, rad, for spatial rigid
    /// bodies; `[phi]` for planar rigid bodies; empty list entries for point masses).
    pub orientations_rad: Vec<Vec<f64>>,
    /// Grid poses evaluated (positions x orientations).
    pub poses_evaluated: usize,
    /// Poses with a cable of zero length (rejected).
    pub singular_poses: usize,
    /// Poses where the facet walk and the capacity margin disagreed (rejected).
    pub disagreements: usize,
    /// The feasible poses, in grid order (orientation fastest).
    pub entries: Vec<HoldEntry>,
}

/// File name of cable `cable`'s table inside a table folder: `residual-table-cable<i>.json`.
pub fn residual_table_file_name(cable: usize) -> String {
    format!("residual-table-cable{cable}.json")
}

/// Per-thread evaluation workspace.
#[derive(Clone)]
struct Eval {
    kin: Kinematics,
    walk: DirectWec,
    zono: WrenchZonotope,
}

/// What one grid pose gave.
enum Outcome {
    Singular,
    Rejected,
    Disagree,
    Hold(f64),
}

impl ResidualTable {
    /// Builds the table of `robot` after a cut of `failed_cable`. `progress(done, total)` is
    /// called (from worker threads) after each grid pose.
    ///
    /// # Errors
    /// [`ResidualTableError::Setting`], `CableIndex` or `TooFewCables` for bad input.
    pub fn build(
        robot: &Robot,
        failed_cable: usize,
        settings: &ResidualTableSettings,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Self, ResidualTableError> {
        let (n, m) = (robot.dof(), robot.n_cables());
        if failed_cable >= m {
            return Err(ResidualTableError::CableIndex {
                cable: failed_cable,
                n_cables: m,
            });
        }
        if m - 1 < n {
            return Err(ResidualTableError::TooFewCables {
                n_cables: m,
                remaining: m - 1,
                dof: n,
            });
        }
        let (lo, hi) = degraded_bounds(robot, failed_cable, settings.tension_margin_n)?;
        let orientations = orientations(robot, &settings.tilts_rad)?;
        let (origin, counts) = grid(robot, settings.step_m)?;
        let n_pos: usize = counts.iter().product();
        let total = n_pos.saturating_mul(orientations.len());
        if total > MAX_GRID_POSES {
            return Err(ResidualTableError::Setting {
                setting: "step_m",
                rule: format!(
                    "{total} grid poses exceed the limit of {MAX_GRID_POSES}: use a larger step"
                ),
            });
        }
        let motion = robot.motion();
        let dim = motion.point_dim();
        let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
        let mut w_ext = [0.0; MAX_DOF];
        w_ext[..dim].copy_from_slice(&g.as_slice()[..dim]);
        // walk direction: gravity (any nonzero direction decides whether 0 is in the range)
        let mut d = [0.0; MAX_DOF];
        if g.norm() > 0.0 {
            for k in 0..dim {
                d[k] = g[k] / g.norm();
            }
        } else {
            d[0] = 1.0;
        }
        let mut mask = [false; MAX_DOF];
        for k in mask.iter_mut().take(dim) {
            *k = true;
        }
        let proto = Eval {
            kin: Kinematics::new(robot),
            walk: DirectWec::new(n, m - 1)?,
            zono: WrenchZonotope::new(n, m - 1)?,
        };
        let done = AtomicUsize::new(0);
        let n_or = orientations.len();
        let step = settings.step_m;
        let outcomes: Vec<(Outcome, [f64; MAX_DOF])> = (0..total)
            .into_par_iter()
            .map_init(
                || proto.clone(),
                |ev, idx| {
                    let (pi, oi) = (idx / n_or, idx % n_or);
                    let mut pose = [0.0; MAX_DOF];
                    let mut rem = pi;
                    for k in (0..dim).rev() {
                        pose[k] = origin[k] + step * (rem % counts[k]) as f64;
                        rem /= counts[k];
                    }
                    pose[dim..n].copy_from_slice(&orientations[oi][..n - dim]);
                    let out = evaluate(
                        ev,
                        &pose[..n],
                        failed_cable,
                        &lo[..m - 1],
                        &hi[..m - 1],
                        &w_ext[..n],
                        &d[..n],
                        &mask[..n],
                    );
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress(k, total);
                    (out, pose)
                },
            )
            .collect();
        let (mut singular, mut disagreements) = (0, 0);
        let mut entries = Vec::new();
        for (out, pose) in outcomes {
            match out {
                Outcome::Singular => singular += 1,
                Outcome::Disagree => disagreements += 1,
                Outcome::Rejected => {}
                Outcome::Hold(margin_n) => entries.push(HoldEntry {
                    pose: pose[..n].to_vec(),
                    margin_n,
                }),
            }
        }
        let mut grid_origin = [0.0; 3];
        grid_origin[..dim].copy_from_slice(&origin[..dim]);
        let mut grid_counts = [1; 3];
        grid_counts[..dim].copy_from_slice(&counts[..dim]);
        Ok(Self {
            format: RESIDUAL_TABLE_FORMAT,
            robot_name: robot.name().to_string(),
            config_hash: robot.config_hash(),
            n_cables: m,
            dof: n,
            failed_cable,
            settings: settings.clone(),
            grid_origin_in_world_m: grid_origin,
            grid_counts,
            orientations_rad: orientations.iter().map(|o| o[..n - dim].to_vec()).collect(),
            poses_evaluated: total,
            singular_poses: singular,
            disagreements,
            entries,
        })
    }

    /// The entry of largest margin, if any.
    pub fn best(&self) -> Option<&HoldEntry> {
        self.entries
            .iter()
            .max_by(|a, b| a.margin_n.total_cmp(&b.margin_n))
    }

    /// The entries as `(pose padded with zeros to MAX_DOF, margin N)`, the form the supervisor's
    /// `RecoveryPlanners::set_hold_candidates` takes.
    pub fn hold_candidates(&self) -> Vec<([f64; MAX_DOF], f64)> {
        self.entries
            .iter()
            .map(|e| {
                let mut p = [0.0; MAX_DOF];
                for (dst, src) in p.iter_mut().zip(&e.pose) {
                    *dst = *src;
                }
                (p, e.margin_n)
            })
            .collect()
    }

    /// Writes the table as JSON.
    ///
    /// # Errors
    /// [`ResidualTableError::Io`] or `Json`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ResidualTableError> {
        let path = path.as_ref();
        let text = serde_json::to_string(self).map_err(|source| ResidualTableError::Json {
            path: path.to_path_buf(),
            source,
        })?;
        std::fs::write(path, text).map_err(|source| ResidualTableError::Io {
            action: "write",
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a table and verifies its stamp against `robot` and `failed_cable` (see
    /// [`ResidualTable::verify`]).
    ///
    /// # Errors
    /// `Io`, `Json`, `Format`, `CableCount`, `StaleHash`, `WrongCable`, `Malformed`.
    pub fn load(
        path: impl AsRef<Path>,
        robot: &Robot,
        failed_cable: usize,
    ) -> Result<Self, ResidualTableError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ResidualTableError::Io {
            action: "read",
            path: path.to_path_buf(),
            source,
        })?;
        let json = |source| ResidualTableError::Json {
            path: path.to_path_buf(),
            source,
        };
        // the format first, so that another version is named as such, not as a parse error
        let value: serde_json::Value = serde_json::from_str(&text).map_err(json)?;
        let found = value.get("format").and_then(serde_json::Value::as_u64);
        if found != Some(u64::from(RESIDUAL_TABLE_FORMAT)) {
            return Err(ResidualTableError::Format {
                path: path.to_path_buf(),
                found,
                expected: RESIDUAL_TABLE_FORMAT,
            });
        }
        let table: Self = serde_json::from_value(value).map_err(json)?;
        table.verify(path, robot, failed_cable)?;
        Ok(table)
    }

    /// Checks the stamp (format, cable count, config hash, failed cable) and the entries
    /// (pose length DOF, finite, margin >= 0); `path` names the table in errors.
    ///
    /// # Errors
    /// `Format`, `CableCount`, `StaleHash`, `WrongCable`, `Malformed`.
    pub fn verify(
        &self,
        path: &Path,
        robot: &Robot,
        failed_cable: usize,
    ) -> Result<(), ResidualTableError> {
        let path_buf = || path.to_path_buf();
        if self.format != RESIDUAL_TABLE_FORMAT {
            return Err(ResidualTableError::Format {
                path: path_buf(),
                found: Some(u64::from(self.format)),
                expected: RESIDUAL_TABLE_FORMAT,
            });
        }
        if self.n_cables != robot.n_cables() {
            return Err(ResidualTableError::CableCount {
                path: path_buf(),
                table: self.n_cables,
                robot: robot.n_cables(),
            });
        }
        if self.config_hash != robot.config_hash() {
            return Err(ResidualTableError::StaleHash {
                path: path_buf(),
                table: self.config_hash,
                robot: robot.config_hash(),
            });
        }
        if self.failed_cable != failed_cable {
            return Err(ResidualTableError::WrongCable {
                path: path_buf(),
                table: self.failed_cable,
                expected: failed_cable,
            });
        }
        if self.dof != robot.dof() {
            return Err(ResidualTableError::Malformed {
                path: path_buf(),
                what: format!("dof {} for a robot of {} DOF", self.dof, robot.dof()),
            });
        }
        for (k, e) in self.entries.iter().enumerate() {
            if e.pose.len() != self.dof
                || !e.pose.iter().all(|v| v.is_finite())
                || !(e.margin_n >= 0.0 && e.margin_n.is_finite())
            {
                return Err(ResidualTableError::Malformed {
                    path: path_buf(),
                    what: format!(
                        "entry {k}: pose of {} values (expected {}) or margin {} N not finite \
                         and >= 0",
                        e.pose.len(),
                        self.dof,
                        e.margin_n
                    ),
                });
            }
        }
        Ok(())
    }
}

/// Degraded bounds of the remaining cables (failed cable's entry removed), N.
fn degraded_bounds(
    robot: &Robot,
    failed: usize,
    margin_n: f64,
) -> Result<([f64; MAX_CABLES], [f64; MAX_CABLES]), ResidualTableError> {
    if !(margin_n >= 0.0 && margin_n.is_finite()) {
        return Err(ResidualTableError::Setting {
            setting: "tension_margin_n",
            rule: format!("must be finite and >= 0, got {margin_n}"),
        });
    }
    let (mut lo, mut hi) = ([0.0; MAX_CABLES], [0.0; MAX_CABLES]);
    let mut k = 0;
    for (i, c) in robot.cables().iter().enumerate().take(MAX_CABLES) {
        if i == failed {
            continue;
        }
        lo[k] = c.tension_min_n + margin_n;
        hi[k] = c.tension_max_n - margin_n;
        if lo[k] > hi[k] {
            return Err(ResidualTableError::Setting {
                setting: "tension_margin_n",
                rule: format!(
                    "{margin_n} N on both bounds empties the range [{}, {}] N of cable {i}",
                    c.tension_min_n, c.tension_max_n
                ),
            });
        }
        k += 1;
    }
    Ok((lo, hi))
}

/// The orientations (rotational coordinates, padded to 3) evaluated at every position.
fn orientations(robot: &Robot, tilts: &[f64]) -> Result<Vec<[f64; 3]>, ResidualTableError> {
    for &t in tilts {
        if !(t > 0.0 && t < std::f64::consts::PI) {
            return Err(ResidualTableError::Setting {
                setting: "tilts_rad",
                rule: format!("each tilt must lie in (0, pi) rad, got {t}"),
            });
        }
    }
    let home = robot.home_pose();
    Ok(match robot.motion() {
        MotionType::SpatialRigidBody => {
            let h = Vector3::new(home[3], home[4], home[5]);
            let r0 = rotation_from_vector(&h);
            let mut out = vec![[h.x, h.y, h.z]];
            for &t in tilts {
                for axis in [Vector3::x_axis(), Vector3::y_axis()] {
                    for sign in [1.0, -1.0] {
                        let r = Rotation3::from_axis_angle(&axis, sign * t).into_inner() * r0;
                        let v = vector_from_rotation(&r);
                        out.push([v.x, v.y, v.z]);
                    }
                }
            }
            out
        }
        MotionType::PlanarRigidBody => {
            let mut out = vec![[home[2], 0.0, 0.0]];
            for &t in tilts {
                out.push([home[2] + t, 0.0, 0.0]);
                out.push([home[2] - t, 0.0, 0.0]);
            }
            out
        }
        _ => {
            if !tilts.is_empty() {
                return Err(ResidualTableError::Setting {
                    setting: "tilts_rad",
                    rule: format!(
                        "the {} robot has no orientation: give no tilts",
                        robot.motion().as_str()
                    ),
                });
            }
            vec![[0.0; 3]]
        }
    })
}

/// Grid origin and counts per translational axis, centred in the collision box.
fn grid(robot: &Robot, step_m: f64) -> Result<([f64; 3], [usize; 3]), ResidualTableError> {
    if !(step_m > 0.0 && step_m.is_finite()) {
        return Err(ResidualTableError::Setting {
            setting: "step_m",
            rule: format!("must be finite and > 0, got {step_m}"),
        });
    }
    let b = robot.collision_box();
    let (mut origin, mut counts) = ([0.0; 3], [1; 3]);
    for k in 0..robot.motion().point_dim() {
        let span = (b.max_in_world[k] - b.min_in_world[k]).max(0.0);
        let steps = (span / step_m + 1e-9).floor();
        if steps > MAX_GRID_POSES as f64 {
            return Err(ResidualTableError::Setting {
                setting: "step_m",
                rule: format!("{step_m} m gives more than {MAX_GRID_POSES} values on axis {k}"),
            });
        }
        counts[k] = steps as usize + 1;
        origin[k] = b.min_in_world[k] + 0.5 * (span - steps * step_m);
    }
    Ok((origin, counts))
}

/// Feasibility (facet walk) and force capacity margin of one pose.
#[allow(clippy::too_many_arguments)]
fn evaluate(
    ev: &mut Eval,
    pose: &[f64],
    failed: usize,
    lo: &[f64],
    hi: &[f64],
    w_ext: &[f64],
    d: &[f64],
    mask: &[bool],
) -> Outcome {
    let n = pose.len();
    match ev.kin.update(pose) {
        Ok(IkStatus::Regular) => {}
        _ => return Outcome::Singular,
    }
    let m = ev.kin.n_cables();
    let full = ev.kin.structure_slice();
    let mut s = [0.0; MAX_DOF * MAX_CABLES];
    s[..failed * n].copy_from_slice(&full[..failed * n]);
    s[failed * n..(m - 1) * n].copy_from_slice(&full[(failed + 1) * n..m * n]);
    let sv = DMatrixView::from_slice(&s[..(m - 1) * n], n, m - 1);
    let (mut ta, mut tb) = ([0.0; MAX_CABLES], [0.0; MAX_CABLES]);
    let walk = match ev.walk.solve_wec(
        sv,
        lo,
        hi,
        Some(w_ext),
        d,
        &mut ta[..m - 1],
        &mut tb[..m - 1],
    ) {
        Ok(r) => r.status == WecStatus::Feasible,
        Err(_) => return Outcome::Singular,
    };
    if ev.zono.compute(sv, lo, hi, Some(w_ext)).is_err() {
        return Outcome::Singular;
    }
    let margin = match ev.zono.capacity_margin_subspace(None, mask) {
        Ok(r) => match r.status {
            MarginStatus::Degenerate { feasible } => feasible.then_some(0.0),
            _ => (r.margin >= 0.0).then_some(r.margin),
        },
        Err(_) => return Outcome::Singular,
    };
    match (walk, margin) {
        (true, Some(mg)) => Outcome::Hold(mg),
        (false, None) => Outcome::Rejected,
        _ => Outcome::Disagree,
    }
}
