//! Scenario files (`configs/scenarios/*.toml`): trajectory, encoder model, drive watchdog and
//! timed faults. Parsed into raw serde structs (`deny_unknown_fields`), then validated into
//! [`Scenario`]; an error names the field (`faults[2].cable`). The full schema (top level,
//! `[trajectory]`, `[encoder]`, `[drive]`) is documented in `configs/scenarios/README.md`.
//!
//! Faults: `[[faults]]` tables with `at_s` (simulated time, s), `kind` and its keys:
//!
//! | `kind` | keys | effect |
//! |---|---|---|
//! | `cut_cable` | `cable` | the cable breaks (model cut: tension 0 from now on, its drum spins free under its motor torque); several cuts of different cables are allowed (a second cut during a recovery), the same cable twice is rejected |
//! | `slip_cable` | `cable`, `factor` in (0, 1] | from now on only `factor` of the motor torque reaches the drum (slipping transmission): the drum pays cable out until the tension is `factor` times the commanded one (`tau r = factor T` at rest); `factor = 1` stops the slip |
//! | `torque_bias` | `cable`, `bias_nm` | from now on a constant `bias_nm` (N m, finite) adds to the motor torque at the drum, unseen by the drive (it reports the commanded torque); `bias_nm = 0` removes it |
//! | `bad_value` | `field`, `cable`, `value`, `count` (1) | overwrites `field[cable]` in `count` samples, sealed with a valid CRC. `field`: `angle_rad`, `rate_rad_s`, `tension_n`, `torque_nm`, or `t_mono_ns` (the header timestamp; `step:X` only, X in s, may be negative). `value`: `nan`, `inf`, `neg_inf`, `huge` (1e308), `subnormal` (the smallest positive subnormal, 4.9e-324), `step:X` (the true value + X: a step jump; a large `count` makes it persistent) |
//! | `stall` | `duration_s` | no sample for round(duration / period) cycles; the plant runs on; no sequence numbers used |
//! | `drop` | `count` (1) | `count` samples not published (a sequence gap) |
//! | `duplicate` | `count` (1) | `count` samples each published twice |
//! | `reorder` | `count` (1) | `count` pairs of consecutive samples swapped: sample k is held back and published right after sample k+1 ([`crate::StepReport::late`]) |
//! | `bit_flip` | `count` (1) | `count` samples get one bit flipped after sealing (CRC error) |
//! | `wrong_config_hash` | `count` (1) | `count` samples carry a wrong robot config hash (bitwise NOT of the real one) |
//! | `new_session` | - | the stream restarts: new session id, sequence from 1; the drive keeps its state and flight |
//! | `restart` | `duration_s` (0) | in-place drive restart: for `duration_s` the process is down (no samples, no commands read, motors off, brakes hold the drums); then it comes up as a fresh process: new session id, sequence from 1, no command memory (watchdog reset), drive state `Nominal`, its own controller holding the platform where it is |
//! | `exit` | `exit_code` (3) | the process exits (in-process: [`crate::StepReport::exit`]) |

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{SimError, invalid};
pub use crate::fault::{BadValue, Fault, FaultKind, SampleField};
use crate::fault::{RawFault, parse_fault};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    #[serde(default)]
    description: String,
    robot: String,
    duration_s: f64,
    #[serde(default = "default_period")]
    period_s: f64,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    expect: Option<RawExpect>,
    trajectory: RawTrajectory,
    #[serde(default)]
    encoder: RawEncoder,
    #[serde(default)]
    drive: RawDrive,
    #[serde(default)]
    faults: Vec<RawFault>,
}

fn default_period() -> f64 {
    0.001
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExpect {
    recovery: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTrajectory {
    waypoints: Vec<RawWaypoint>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWaypoint {
    t_s: f64,
    position_m: Vec<f64>,
    #[serde(default)]
    orientation_rad: Option<RawOrientation>,
}

/// A waypoint orientation: the angle about z (planar rigid bodies) or a rotation vector.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawOrientation {
    Angle(f64),
    Vector(Vec<f64>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEncoder {
    #[serde(default = "half")]
    angle_noise_counts: f64,
    #[serde(default)]
    rate_noise_rad_s: f64,
    #[serde(default)]
    measure_tension: bool,
    #[serde(default)]
    tension_noise_n: f64,
}

fn half() -> f64 {
    0.5
}

impl Default for RawEncoder {
    fn default() -> Self {
        Self {
            angle_noise_counts: 0.5,
            rate_noise_rad_s: 0.0,
            measure_tension: false,
            tension_noise_n: 0.0,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrive {
    #[serde(default = "default_tcmd")]
    command_timeout_s: f64,
    #[serde(default = "default_bw")]
    bandwidth_hz: f64,
    #[serde(default = "default_zeta")]
    damping_ratio: f64,
}

fn default_tcmd() -> f64 {
    0.02
}
fn default_bw() -> f64 {
    1.0
}
fn default_zeta() -> f64 {
    1.0
}

impl Default for RawDrive {
    fn default() -> Self {
        Self {
            command_timeout_s: default_tcmd(),
            bandwidth_hz: default_bw(),
            damping_ratio: default_zeta(),
        }
    }
}

/// A rest-to-rest waypoint of the nominal trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Time, s.
    pub t_s: f64,
    /// Position in world, m (z = 0 for planar robots).
    pub position_in_world_m: [f64; 3],
}

/// Encoder model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderModel {
    /// Gaussian angle noise before quantisation, std dev in encoder counts.
    pub angle_noise_counts: f64,
    /// Gaussian rate noise, std dev rad/s.
    pub rate_noise_rad_s: f64,
    /// Publish measured tensions (else NaN and the flag clear).
    pub measure_tension: bool,
    /// Gaussian tension noise, std dev N.
    pub tension_noise_n: f64,
}

/// Drive-side settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveSettings {
    /// Watchdog: no valid command for this long while following the guard -> local stop, s.
    pub command_timeout_s: f64,
    /// Nominal task-space controller bandwidth, Hz.
    pub bandwidth_hz: f64,
    /// Nominal controller damping ratio.
    pub damping_ratio: f64,
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Scenario name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Robot description path, resolved relative to the scenario file.
    pub robot_path: PathBuf,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Drive cycle period, s (1 ms = 1 kHz).
    pub period_s: f64,
    /// Default RNG seed (the caller may override).
    pub seed: u64,
    /// Expected recovery kind (`ellipse`, `linear`, `fallback`), for end-to-end tests.
    pub expected_recovery: Option<String>,
    /// Nominal trajectory, at least one waypoint, strictly increasing times.
    pub waypoints: Vec<Waypoint>,
    /// Orientation of the waypoints (rigid bodies): entry `k` is waypoint `k`'s rotation
    /// vector platform -> world, rad (planar: `[0, 0, phi]`); entries missing (the vector is
    /// shorter than `waypoints`, empty when no waypoint gives `orientation_rad`) are the
    /// identity. Interpolated as in [`crate::trajectory::reference_pose`].
    pub waypoint_orientations_rad: Vec<[f64; 3]>,
    /// Encoder model.
    pub encoder: EncoderModel,
    /// Drive settings.
    pub drive: DriveSettings,
    /// Faults sorted by time.
    pub faults: Vec<Fault>,
}

pub(crate) fn pos(x: f64, field: &str) -> Result<(), SimError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite and > 0, got {x}")))
    }
}

pub(crate) fn nonneg(x: f64, field: &str) -> Result<(), SimError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite and >= 0, got {x}")))
    }
}

impl Scenario {
    /// Loads and validates a scenario file.
    pub fn from_toml_path(path: impl AsRef<Path>) -> Result<Self, SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_toml_str(&text, &path.display().to_string(), base)
    }

    /// Parses and validates scenario text; `base_dir` resolves the relative `robot` path.
    pub fn from_toml_str(text: &str, origin: &str, base_dir: &Path) -> Result<Self, SimError> {
        let raw: RawScenario = toml::from_str(text).map_err(|e| SimError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        Self::try_from_raw(raw, base_dir)
    }

    fn try_from_raw(raw: RawScenario, base_dir: &Path) -> Result<Self, SimError> {
        if raw.name.trim().is_empty() {
            return Err(invalid("name", "must not be empty"));
        }
        pos(raw.duration_s, "duration_s")?;
        pos(raw.period_s, "period_s")?;
        if raw.period_s > 0.1 {
            return Err(invalid("period_s", "must be <= 0.1 s"));
        }
        if let Some(r) = raw.expect.as_ref().and_then(|e| e.recovery.as_deref())
            && !matches!(r, "ellipse" | "linear" | "fallback")
        {
            return Err(invalid(
                "expect.recovery",
                format!("must be ellipse, linear or fallback, got {r:?}"),
            ));
        }
        let mut waypoints = Vec::with_capacity(raw.trajectory.waypoints.len());
        let mut orientations = Vec::with_capacity(raw.trajectory.waypoints.len());
        let mut any_orientation = false;
        for (k, w) in raw.trajectory.waypoints.iter().enumerate() {
            let f = format!("trajectory.waypoints[{k}]");
            nonneg(w.t_s, &format!("{f}.t_s"))?;
            if !(2..=3).contains(&w.position_m.len()) || w.position_m.iter().any(|x| !x.is_finite())
            {
                return Err(invalid(
                    format!("{f}.position_m"),
                    "must hold 2 or 3 finite numbers",
                ));
            }
            if let Some(prev) = waypoints.last().map(|p: &Waypoint| p.t_s)
                && w.t_s <= prev
            {
                return Err(invalid(
                    format!("{f}.t_s"),
                    "waypoint times must increase strictly",
                ));
            }
            let th = match &w.orientation_rad {
                None => [0.0; 3],
                Some(RawOrientation::Angle(a)) => [0.0, 0.0, *a],
                Some(RawOrientation::Vector(v)) if v.len() == 3 => [v[0], v[1], v[2]],
                Some(RawOrientation::Vector(_)) => {
                    return Err(invalid(
                        format!("{f}.orientation_rad"),
                        "must be an angle about z (planar) or a rotation vector of 3 numbers",
                    ));
                }
            };
            let norm = th.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !norm.is_finite() || norm >= core::f64::consts::PI {
                return Err(invalid(
                    format!("{f}.orientation_rad"),
                    format!("must be finite with a rotation angle below pi, got {norm} rad"),
                ));
            }
            any_orientation |= w.orientation_rad.is_some();
            orientations.push(th);
            let mut p = [0.0; 3];
            p[..w.position_m.len()].copy_from_slice(&w.position_m);
            waypoints.push(Waypoint {
                t_s: w.t_s,
                position_in_world_m: p,
            });
        }
        if waypoints.is_empty() {
            return Err(invalid(
                "trajectory.waypoints",
                "needs at least one waypoint",
            ));
        }
        let e = &raw.encoder;
        nonneg(e.angle_noise_counts, "encoder.angle_noise_counts")?;
        nonneg(e.rate_noise_rad_s, "encoder.rate_noise_rad_s")?;
        nonneg(e.tension_noise_n, "encoder.tension_noise_n")?;
        let d = &raw.drive;
        pos(d.command_timeout_s, "drive.command_timeout_s")?;
        pos(d.bandwidth_hz, "drive.bandwidth_hz")?;
        pos(d.damping_ratio, "drive.damping_ratio")?;
        let mut faults = Vec::with_capacity(raw.faults.len());
        for (k, f) in raw.faults.iter().enumerate() {
            faults.push(parse_fault(f, k)?);
        }
        for (k, f) in faults.iter().enumerate() {
            if let FaultKind::CutCable { cable } = f.kind
                && faults[..k]
                    .iter()
                    .any(|g| g.kind == FaultKind::CutCable { cable })
            {
                return Err(invalid(
                    format!("faults[{k}].cable"),
                    format!("cable {cable} is cut twice"),
                ));
            }
        }
        faults.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        Ok(Self {
            name: raw.name,
            description: raw.description,
            robot_path: base_dir.join(&raw.robot),
            duration_s: raw.duration_s,
            period_s: raw.period_s,
            seed: raw.seed,
            expected_recovery: raw.expect.and_then(|e| e.recovery),
            waypoints,
            waypoint_orientations_rad: if any_orientation {
                orientations
            } else {
                Vec::new()
            },
            encoder: EncoderModel {
                angle_noise_counts: e.angle_noise_counts,
                rate_noise_rad_s: e.rate_noise_rad_s,
                measure_tension: e.measure_tension,
                tension_noise_n: e.tension_noise_n,
            },
            drive: DriveSettings {
                command_timeout_s: d.command_timeout_s,
                bandwidth_hz: d.bandwidth_hz,
                damping_ratio: d.damping_ratio,
            },
            faults,
        })
    }

    /// Re-targets the scenario's first cable-cut fault to `cable` (and, with `at_s`, to that
    /// time; faults stay sorted by time). Off the real-time path (the drive binary's
    /// `--cut-cable` / `--cut-at-s`).
    ///
    /// # Errors
    /// [`SimError::Invalid`] when the scenario has no cut, `at_s` is negative or not finite,
    /// or `cable` is already cut by another fault. The cable index is checked against the
    /// robot by `DriveSim::new`.
    pub fn with_cut_cable(mut self, cable: usize, at_s: Option<f64>) -> Result<Self, SimError> {
        let Some(k) = self
            .faults
            .iter()
            .position(|f| matches!(f.kind, FaultKind::CutCable { .. }))
        else {
            return Err(invalid("faults", "the scenario cuts no cable to re-target"));
        };
        if self
            .faults
            .iter()
            .enumerate()
            .any(|(j, f)| j != k && f.kind == FaultKind::CutCable { cable })
        {
            return Err(invalid(
                format!("faults[{k}].cable"),
                format!("cable {cable} is cut twice"),
            ));
        }
        self.faults[k].kind = FaultKind::CutCable { cable };
        if let Some(t) = at_s {
            nonneg(t, &format!("faults[{k}].at_s"))?;
            self.faults[k].at_s = t;
            self.faults.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        }
        Ok(self)
    }

    /// The first cable-cut fault (or counterweight release), if any: `(cable, at_s)`.
    pub fn first_cut(&self) -> Option<(usize, f64)> {
        self.faults.iter().find_map(|f| match f.kind {
            FaultKind::CutCable { cable } | FaultKind::ReleaseCounterweight { cable } => {
                Some((cable, f.at_s))
            }
            _ => None,
        })
    }
}
