//! Plant mismatch: a drive plant that differs from the robot file the guard keeps.
//!
//! A [`Mismatch`] is drawn from a seed and [`MismatchRanges`]; [`Mismatch::plant_robot`]
//! rewrites the robot description (platform mass and inertia, centre of mass, per-cable
//! anchors, attachments, drum radius, winch inertia and viscous damping, cable `EA` and axial
//! damping) into the plant's robot, and [`crate::DriveSim::with_mismatch`] runs the drive on
//! it with the effects a robot file cannot express (Coulomb winch friction, encoder noise
//! scale, motor-torque measurement noise, a one-sample sensor delay). The drive's own
//! controller and the config hash on every sample stay the nominal robot's: only the plant
//! changes.
//!
//! Default ranges ([`MismatchRanges::default`]), every draw uniform in its range:
//!
//! | quantity | default | applies to |
//! |---|---|---|
//! | platform mass | x [0.9, 1.1] | all |
//! | platform inertia | x [0.8, 1.2] (one scale for the matrix / `Izz`) | rigid bodies |
//! | centre-of-mass offset | +- 5 mm per axis (every attachment moves by minus it) | rigid bodies |
//! | winch inertia | x [1, 6] per cable | all |
//! | viscous winch friction | x [0.5, 3] of the file's `winch_damping` per cable | all |
//! | Coulomb winch friction | [0, 1 %] of `r_i tension_max_i` per cable, N m | all |
//! | cable `EA` | x [0.5, 2] per cable | all |
//! | cable axial damping | x [0.5, 2] per cable | all |
//! | anchor error | +- 5 mm per axis per cable (planar: x, y) | all |
//! | attachment error | +- 5 mm per axis per cable | rigid bodies |
//! | drum radius | x [0.997, 1.003] per cable | all |
//! | encoder noise | x [1, 2] of the scenario's angle and rate noise | all |
//! | motor-torque noise | std dev [0, 0.5 %] of `r_i tension_max_i` per cable, N m (on the reported torque) | all |
//! | sensor delay | one sample with probability 0.5 (angles, rates, tensions of the previous cycle) | all |
//!
//! [`Mismatch::none`] is the identity: a drive built with it on the nominal robot is
//! bit-identical to [`crate::DriveSim::new`].

use cdpr_model::{MAX_CABLES, MotionType, Robot};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::error::{SimError, invalid};

/// Ranges of the mismatch draws (see the module table for the defaults). Relative ranges
/// are `[lo, hi]` scale factors; absolute ones are symmetric half-widths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MismatchRanges {
    /// Platform mass scale `[lo, hi]`.
    pub mass_scale: [f64; 2],
    /// Platform inertia scale `[lo, hi]` (rigid bodies).
    pub inertia_scale: [f64; 2],
    /// Centre-of-mass offset half-width per axis, m (rigid bodies).
    pub com_offset_m: f64,
    /// Winch inertia scale `[lo, hi]`.
    pub winch_inertia_scale: [f64; 2],
    /// Viscous winch friction scale `[lo, hi]`.
    pub winch_viscous_scale: [f64; 2],
    /// Coulomb winch friction `[lo, hi]` as a fraction of `r_i tension_max_i`.
    pub winch_coulomb_frac: [f64; 2],
    /// Cable `EA` scale `[lo, hi]`.
    pub ea_scale: [f64; 2],
    /// Cable axial damping scale `[lo, hi]`.
    pub cable_damping_scale: [f64; 2],
    /// Anchor error half-width per axis, m.
    pub anchor_error_m: f64,
    /// Attachment error half-width per axis, m (rigid bodies).
    pub attachment_error_m: f64,
    /// Drum radius relative half-width (0.003 = +- 0.3 %).
    pub drum_radius_rel: f64,
    /// Encoder noise scale `[lo, hi]` (angle and rate noise of the scenario).
    pub encoder_noise_scale: [f64; 2],
    /// Motor-torque measurement noise std dev `[lo, hi]` as a fraction of `r_i tension_max_i`.
    pub torque_noise_frac: [f64; 2],
    /// Probability of a one-sample sensor delay.
    pub sensor_delay_probability: f64,
}

impl Default for MismatchRanges {
    fn default() -> Self {
        Self {
            mass_scale: [0.9, 1.1],
            inertia_scale: [0.8, 1.2],
            com_offset_m: 0.005,
            winch_inertia_scale: [1.0, 6.0],
            winch_viscous_scale: [0.5, 3.0],
            winch_coulomb_frac: [0.0, 0.01],
            ea_scale: [0.5, 2.0],
            cable_damping_scale: [0.5, 2.0],
            anchor_error_m: 0.005,
            attachment_error_m: 0.005,
            drum_radius_rel: 0.003,
            encoder_noise_scale: [1.0, 2.0],
            torque_noise_frac: [0.0, 0.005],
            sensor_delay_probability: 0.5,
        }
    }
}

impl MismatchRanges {
    /// No mismatch: every scale 1, every offset and noise 0, no delay.
    pub fn zero() -> Self {
        Self {
            mass_scale: [1.0; 2],
            inertia_scale: [1.0; 2],
            com_offset_m: 0.0,
            winch_inertia_scale: [1.0; 2],
            winch_viscous_scale: [1.0; 2],
            winch_coulomb_frac: [0.0; 2],
            ea_scale: [1.0; 2],
            cable_damping_scale: [1.0; 2],
            anchor_error_m: 0.0,
            attachment_error_m: 0.0,
            drum_radius_rel: 0.0,
            encoder_noise_scale: [1.0; 2],
            torque_noise_frac: [0.0; 2],
            sensor_delay_probability: 0.0,
        }
    }

    /// Checks every range: finite, `lo <= hi`, scales > 0, fractions and half-widths >= 0,
    /// the drum radius half-width below 1, the delay probability in [0, 1].
    ///
    /// # Errors
    /// [`SimError::Invalid`] naming the field.
    pub fn validate(&self) -> Result<(), SimError> {
        // `positive`: the lower bound must be > 0 (a scale of a physical parameter that
        // must stay positive), else >= 0
        let scale = |r: [f64; 2], f: &str, positive: bool| -> Result<(), SimError> {
            let lo_ok = if positive { r[0] > 0.0 } else { r[0] >= 0.0 };
            if r.iter().all(|x| x.is_finite()) && r[0] <= r[1] && lo_ok {
                Ok(())
            } else {
                Err(invalid(
                    f,
                    format!(
                        "needs finite lo <= hi with lo {} 0, got {r:?}",
                        if positive { ">" } else { ">=" }
                    ),
                ))
            }
        };
        scale(self.mass_scale, "mismatch.mass_scale", true)?;
        scale(self.inertia_scale, "mismatch.inertia_scale", true)?;
        scale(
            self.winch_inertia_scale,
            "mismatch.winch_inertia_scale",
            true,
        )?;
        scale(
            self.winch_viscous_scale,
            "mismatch.winch_viscous_scale",
            false,
        )?;
        scale(
            self.winch_coulomb_frac,
            "mismatch.winch_coulomb_frac",
            false,
        )?;
        scale(self.ea_scale, "mismatch.ea_scale", true)?;
        scale(
            self.cable_damping_scale,
            "mismatch.cable_damping_scale",
            false,
        )?;
        scale(
            self.encoder_noise_scale,
            "mismatch.encoder_noise_scale",
            false,
        )?;
        scale(self.torque_noise_frac, "mismatch.torque_noise_frac", false)?;
        let half = |x: f64, f: &str, max: f64| -> Result<(), SimError> {
            if x.is_finite() && (0.0..max).contains(&x) {
                Ok(())
            } else {
                Err(invalid(f, format!("must be in [0, {max}), got {x}")))
            }
        };
        half(self.com_offset_m, "mismatch.com_offset_m", f64::MAX)?;
        half(self.anchor_error_m, "mismatch.anchor_error_m", f64::MAX)?;
        half(
            self.attachment_error_m,
            "mismatch.attachment_error_m",
            f64::MAX,
        )?;
        half(self.drum_radius_rel, "mismatch.drum_radius_rel", 1.0)?;
        let p = self.sensor_delay_probability;
        if !(0.0..=1.0).contains(&p) {
            return Err(invalid(
                "mismatch.sensor_delay_probability",
                format!("must be in [0, 1], got {p}"),
            ));
        }
        Ok(())
    }
}

/// Per-cable draws of a [`Mismatch`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CableMismatch {
    /// Winch inertia scale.
    pub winch_inertia_scale: f64,
    /// Viscous winch friction scale.
    pub winch_viscous_scale: f64,
    /// Coulomb winch friction torque, N m.
    pub coulomb_nm: f64,
    /// Cable `EA` scale.
    pub ea_scale: f64,
    /// Cable axial damping scale.
    pub damping_scale: f64,
    /// Anchor error in world, m.
    pub anchor_error_m: [f64; 3],
    /// Attachment error in the platform frame, m.
    pub attachment_error_m: [f64; 3],
    /// Drum radius scale.
    pub drum_radius_scale: f64,
    /// Motor-torque measurement noise std dev, N m.
    pub torque_noise_nm: f64,
}

impl CableMismatch {
    const NONE: CableMismatch = CableMismatch {
        winch_inertia_scale: 1.0,
        winch_viscous_scale: 1.0,
        coulomb_nm: 0.0,
        ea_scale: 1.0,
        damping_scale: 1.0,
        anchor_error_m: [0.0; 3],
        attachment_error_m: [0.0; 3],
        drum_radius_scale: 1.0,
        torque_noise_nm: 0.0,
    };
}

/// One drawn plant mismatch (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mismatch {
    /// Platform mass scale.
    pub mass_scale: f64,
    /// Platform inertia scale (rigid bodies; 1 for point masses).
    pub inertia_scale: f64,
    /// Centre-of-mass offset in the platform frame, m (rigid bodies; 0 for point masses).
    pub com_offset_m: [f64; 3],
    /// Encoder noise scale.
    pub encoder_noise_scale: f64,
    /// One-sample sensor delay.
    pub sensor_delay: bool,
    /// Per cable.
    pub cables: Vec<CableMismatch>,
}

fn uniform<R: Rng + ?Sized>(rng: &mut R, r: [f64; 2]) -> f64 {
    if r[1] > r[0] {
        rng.random_range(r[0]..=r[1])
    } else {
        r[0]
    }
}

fn sym<R: Rng + ?Sized>(rng: &mut R, half: f64) -> f64 {
    if half > 0.0 {
        rng.random_range(-half..=half)
    } else {
        0.0
    }
}

impl Mismatch {
    /// The identity for `n_cables` cables.
    pub fn none(n_cables: usize) -> Self {
        Self {
            mass_scale: 1.0,
            inertia_scale: 1.0,
            com_offset_m: [0.0; 3],
            encoder_noise_scale: 1.0,
            sensor_delay: false,
            cables: vec![CableMismatch::NONE; n_cables.min(MAX_CABLES)],
        }
    }

    /// True when this is the identity (every scale 1, every offset and noise 0, no delay).
    #[allow(clippy::float_cmp)] // exact: the identity is exactly 1 / 0, nothing else is
    pub fn is_none(&self) -> bool {
        self.mass_scale == 1.0
            && self.inertia_scale == 1.0
            && self.com_offset_m == [0.0; 3]
            && self.encoder_noise_scale == 1.0
            && !self.sensor_delay
            && self.cables.iter().all(|c| *c == CableMismatch::NONE)
    }

    /// Draws a mismatch for `robot` within `ranges` (validated first). Offsets that the motion
    /// type cannot express stay 0 (point masses: no inertia, centre-of-mass or attachment
    /// errors; planar: no z components).
    ///
    /// # Errors
    /// [`SimError::Invalid`] for bad ranges.
    pub fn draw<R: Rng + ?Sized>(
        robot: &Robot,
        ranges: &MismatchRanges,
        rng: &mut R,
    ) -> Result<Self, SimError> {
        ranges.validate()?;
        let motion = robot.motion();
        let rigid = motion.is_rigid();
        let dims = if motion.is_planar() { 2 } else { 3 };
        let mut m = Self::none(robot.n_cables());
        m.mass_scale = uniform(rng, ranges.mass_scale);
        if rigid {
            m.inertia_scale = uniform(rng, ranges.inertia_scale);
            for k in 0..dims {
                m.com_offset_m[k] = sym(rng, ranges.com_offset_m);
            }
        }
        m.encoder_noise_scale = uniform(rng, ranges.encoder_noise_scale);
        m.sensor_delay = ranges.sensor_delay_probability > 0.0
            && rng.random_bool(ranges.sensor_delay_probability);
        for (c, cable) in m.cables.iter_mut().zip(robot.cables()) {
            let torque_ref_nm = cable.drum_radius_m * cable.tension_max_n;
            c.winch_inertia_scale = uniform(rng, ranges.winch_inertia_scale);
            c.winch_viscous_scale = uniform(rng, ranges.winch_viscous_scale);
            c.coulomb_nm = uniform(rng, ranges.winch_coulomb_frac) * torque_ref_nm;
            c.ea_scale = uniform(rng, ranges.ea_scale);
            c.damping_scale = uniform(rng, ranges.cable_damping_scale);
            for k in 0..dims {
                c.anchor_error_m[k] = sym(rng, ranges.anchor_error_m);
            }
            if rigid {
                for k in 0..dims {
                    c.attachment_error_m[k] = sym(rng, ranges.attachment_error_m);
                }
            }
            c.drum_radius_scale = 1.0 + sym(rng, ranges.drum_radius_rel);
            c.torque_noise_nm = uniform(rng, ranges.torque_noise_frac) * torque_ref_nm;
        }
        Ok(m)
    }

    /// The plant's robot: the nominal description `robot_toml` (the robot file's text) with
    /// this mismatch applied to the platform and cable keys, re-validated by
    /// [`Robot::from_toml_str`] (its config hash differs from the nominal one; the drive
    /// stamps the nominal hash).
    ///
    /// # Errors
    /// [`SimError::Parse`] for text that is not a robot table of the expected shape,
    /// [`SimError::Robot`] when the mismatched robot fails validation, [`SimError::Invalid`]
    /// when the cable count differs from the draw.
    pub fn plant_robot(&self, robot_toml: &str, origin: &str) -> Result<Robot, SimError> {
        let parse_err = |message: String| SimError::Parse {
            origin: origin.to_owned(),
            message,
        };
        let mut t: toml::Table = robot_toml
            .parse()
            .map_err(|e: toml::de::Error| parse_err(e.to_string()))?;
        let rigid = t
            .get("motion")
            .and_then(toml::Value::as_str)
            .and_then(MotionType::from_name)
            .is_some_and(MotionType::is_rigid);
        if let Some(p) = t.get_mut("platform").and_then(toml::Value::as_table_mut) {
            scale_key(p, "mass_kg", self.mass_scale);
            scale_key(p, "inertia_zz_kg_m2", self.inertia_scale);
            if let Some(rows) = p
                .get_mut("inertia_in_platform_kg_m2")
                .and_then(toml::Value::as_array_mut)
            {
                for row in rows.iter_mut().filter_map(toml::Value::as_array_mut) {
                    for v in row.iter_mut() {
                        scale_value(v, self.inertia_scale);
                    }
                }
            }
        }
        let cables = t
            .get_mut("cables")
            .and_then(toml::Value::as_array_mut)
            .ok_or_else(|| parse_err("no [[cables]] array".to_owned()))?;
        if cables.len() != self.cables.len() {
            return Err(invalid(
                "mismatch.cables",
                format!(
                    "drawn for {} cables, the robot has {}",
                    self.cables.len(),
                    cables.len()
                ),
            ));
        }
        for (c, m) in cables.iter_mut().zip(&self.cables) {
            let Some(c) = c.as_table_mut() else {
                return Err(parse_err("a [[cables]] entry is not a table".to_owned()));
            };
            scale_key(c, "winch_inertia_kg_m2", m.winch_inertia_scale);
            scale_key(c, "winch_damping_nm_s_per_rad", m.winch_viscous_scale);
            scale_key(c, "axial_stiffness_n", m.ea_scale);
            scale_key(c, "axial_damping_n_s", m.damping_scale);
            scale_key(c, "drum_radius_m", m.drum_radius_scale);
            offset_vector(c, "anchor_in_world_m", &m.anchor_error_m);
            if rigid {
                // attachments are relative to the centre of mass: a shifted centre of mass
                // moves every attachment by minus the shift
                let mut d = m.attachment_error_m;
                for (dk, ck) in d.iter_mut().zip(&self.com_offset_m) {
                    *dk -= ck;
                }
                offset_vector(c, "attachment_in_platform_m", &d);
            }
        }
        let text = toml::to_string(&t).map_err(|e| parse_err(e.to_string()))?;
        Ok(Robot::from_toml_str(&text, origin)?)
    }
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Scales a number in place; a scale of exactly 1 leaves the value (and its TOML type) as
/// written, so the identity mismatch rewrites the same robot.
#[allow(clippy::float_cmp)] // exact identity on purpose
fn scale_value(v: &mut toml::Value, s: f64) {
    if let Some(x) = as_f64(v)
        && s != 1.0
    {
        *v = toml::Value::Float(x * s);
    }
}

fn scale_key(t: &mut toml::Table, key: &str, s: f64) {
    if let Some(v) = t.get_mut(key) {
        scale_value(v, s);
    }
}

fn offset_vector(t: &mut toml::Table, key: &str, d: &[f64; 3]) {
    if let Some(a) = t.get_mut(key).and_then(toml::Value::as_array_mut) {
        for (v, dk) in a.iter_mut().zip(d) {
            if let Some(x) = as_f64(v)
                && *dk != 0.0
            {
                *v = toml::Value::Float(x + dk);
            }
        }
    }
}
