//! Scenario files (`configs/scenarios/*.toml`): trajectory, encoder model, drive watchdog and
//! timed faults. Parsed into raw serde structs (`deny_unknown_fields`), then validated into
//! [`Scenario`]. The schema is documented in `configs/scenarios/README.md`.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{SimError, invalid};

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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFault {
    at_s: f64,
    kind: String,
    cable: Option<usize>,
    field: Option<String>,
    value: Option<String>,
    count: Option<u32>,
    duration_s: Option<f64>,
    exit_code: Option<i32>,
}

/// A sample field a [`FaultKind::BadValue`] fault overwrites.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleField {
    /// `angle_rad`.
    Angle,
    /// `rate_rad_s`.
    Rate,
    /// `tension_n`.
    Tension,
    /// `torque_nm`.
    Torque,
}

/// The value a [`FaultKind::BadValue`] fault writes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BadValue {
    /// NaN.
    Nan,
    /// +infinity.
    Inf,
    /// 1e308.
    Huge,
    /// The smallest positive subnormal.
    Subnormal,
    /// The true value plus this step.
    Step(f64),
}

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum FaultKind {
    /// Cable `cable` breaks (tension 0 from now on).
    CutCable {
        /// 0-based cable index.
        cable: usize,
    },
    /// `field[cable]` is overwritten for `count` samples (then sealed: a valid CRC).
    BadValue {
        /// Field.
        field: SampleField,
        /// Cable slot.
        cable: usize,
        /// Written value.
        value: BadValue,
        /// Number of consecutive samples.
        count: u32,
    },
    /// No sample is published for `duration_s` (`round(duration_s / period_s)` cycles; the
    /// plant keeps running and no sequence numbers are used).
    Stall {
        /// Stall length, s.
        duration_s: f64,
    },
    /// `count` samples are not published (their sequence numbers are skipped: a gap).
    Drop {
        /// Number of samples.
        count: u32,
    },
    /// `count` samples are each published twice.
    Duplicate {
        /// Number of samples.
        count: u32,
    },
    /// `count` samples get a flipped bit after sealing (CRC error).
    BitFlip {
        /// Number of samples.
        count: u32,
    },
    /// `count` samples carry a wrong robot config hash.
    WrongConfigHash {
        /// Number of samples.
        count: u32,
    },
    /// The drive starts a new session (new session id, sequence restarts at 1).
    NewSession,
    /// The drive process exits with `exit_code` (in-process: reported to the caller).
    Exit {
        /// Process exit code.
        exit_code: i32,
    },
}

/// A fault at a given simulated time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// Simulated time of injection, s.
    pub at_s: f64,
    /// What happens.
    pub kind: FaultKind,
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
    /// Encoder model.
    pub encoder: EncoderModel,
    /// Drive settings.
    pub drive: DriveSettings,
    /// Faults sorted by time.
    pub faults: Vec<Fault>,
}

fn pos(x: f64, field: &str) -> Result<(), SimError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite and > 0, got {x}")))
    }
}

fn nonneg(x: f64, field: &str) -> Result<(), SimError> {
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

    /// The first cable-cut fault, if any: `(cable, at_s)`.
    pub fn first_cut(&self) -> Option<(usize, f64)> {
        self.faults.iter().find_map(|f| match f.kind {
            FaultKind::CutCable { cable } => Some((cable, f.at_s)),
            _ => None,
        })
    }
}

fn parse_fault(f: &RawFault, k: usize) -> Result<Fault, SimError> {
    let field = |s: &str| format!("faults[{k}].{s}");
    nonneg(f.at_s, &field("at_s"))?;
    let count = || -> Result<u32, SimError> {
        match f.count {
            Some(0) => Err(invalid(field("count"), "must be >= 1")),
            Some(c) => Ok(c),
            None => Ok(1),
        }
    };
    let cable = || {
        f.cable
            .ok_or_else(|| invalid(field("cable"), "required for this kind"))
    };
    let kind = match f.kind.as_str() {
        "cut_cable" => FaultKind::CutCable { cable: cable()? },
        "bad_value" => {
            let sf = match f.field.as_deref() {
                Some("angle_rad") => SampleField::Angle,
                Some("rate_rad_s") => SampleField::Rate,
                Some("tension_n") => SampleField::Tension,
                Some("torque_nm") => SampleField::Torque,
                other => {
                    return Err(invalid(
                        field("field"),
                        format!("angle_rad, rate_rad_s, tension_n or torque_nm, got {other:?}"),
                    ));
                }
            };
            let v = match f.value.as_deref() {
                Some("nan") => BadValue::Nan,
                Some("inf") => BadValue::Inf,
                Some("huge") => BadValue::Huge,
                Some("subnormal") => BadValue::Subnormal,
                Some(s) if s.starts_with("step:") => match s[5..].trim().parse::<f64>() {
                    Ok(x) if x.is_finite() => BadValue::Step(x),
                    _ => return Err(invalid(field("value"), format!("bad step value {s:?}"))),
                },
                other => {
                    return Err(invalid(
                        field("value"),
                        format!("nan, inf, huge, subnormal or step:X, got {other:?}"),
                    ));
                }
            };
            FaultKind::BadValue {
                field: sf,
                cable: cable()?,
                value: v,
                count: count()?,
            }
        }
        "stall" => {
            let d = f
                .duration_s
                .ok_or_else(|| invalid(field("duration_s"), "required for stall"))?;
            pos(d, &field("duration_s"))?;
            FaultKind::Stall { duration_s: d }
        }
        "drop" => FaultKind::Drop { count: count()? },
        "duplicate" => FaultKind::Duplicate { count: count()? },
        "bit_flip" => FaultKind::BitFlip { count: count()? },
        "wrong_config_hash" => FaultKind::WrongConfigHash { count: count()? },
        "new_session" => FaultKind::NewSession,
        "exit" => FaultKind::Exit {
            exit_code: f.exit_code.unwrap_or(3),
        },
        other => {
            return Err(invalid(
                field("kind"),
                format!(
                    "unknown fault kind {other:?} (cut_cable, bad_value, stall, drop, duplicate, bit_flip, wrong_config_hash, new_session, exit)"
                ),
            ));
        }
    };
    Ok(Fault { at_s: f.at_s, kind })
}
