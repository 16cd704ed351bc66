//! The encoder model (quantisation to whole counts after seeded Gaussian noise, rate and
//! tension noise), sample corruption by `bad_value` / `bit_flip` / `wrong_config_hash`
//! faults, and the per-step ground-truth update. Allocation free.

use cdpr_wire::{EncoderSample, FLAG_TENSION_MEASURED, Frame, FrameHeader, FrameKind};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::scenario::{BadValue, SampleField};
use crate::sim::DriveSim;

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * core::f64::consts::PI * u2).cos()
}

fn bad(value: BadValue, truth: f64) -> f64 {
    match value {
        BadValue::Nan => f64::NAN,
        BadValue::Inf => f64::INFINITY,
        BadValue::NegInf => f64::NEG_INFINITY,
        BadValue::Huge => 1e308,
        BadValue::Subnormal => f64::from_bits(1),
        BadValue::Step(d) => truth + d,
    }
}

impl DriveSim {
    pub(crate) fn update_truth(&mut self, t: f64) {
        let st = self.plant.state();
        let tr = &mut self.truth;
        tr.cycles = tr.cycles.saturating_add(1);
        tr.t_s = t;
        tr.position_in_world_m = st.position_in_world_m;
        tr.velocity_in_world_m_s = st.velocity_in_world_m_s;
        tr.orientation_rad = st.orientation_rad;
        tr.angular_rate_rad_s = st.angular_rate_rad_s;
        tr.tension_n = st.tension_n;
        tr.drive_state = match self.state {
            cdpr_wire::DriveState::FollowingGuard => "following_guard",
            cdpr_wire::DriveState::LocalStop => "local_stop",
            _ => "nominal",
        };
        if !tr.cuts.is_empty() {
            for i in 0..self.n {
                let x = st.tension_n[i];
                let lo = &mut tr.tension_min_after_cut_n[i];
                *lo = if lo.is_nan() { x } else { lo.min(x) };
                let hi = &mut tr.tension_max_after_cut_n[i];
                *hi = if hi.is_nan() { x } else { hi.max(x) };
            }
        }
    }

    #[allow(clippy::float_cmp)] // the identity scale 1 leaves the noise bit-identical
    pub(crate) fn write_sample(&mut self, t_mono_ns: u64, out: &mut EncoderSample) {
        let now = *self.plant.state();
        // one-sample sensor delay (plant mismatch): angles, rates and tensions of the cycle
        // before; the motor torque is the one applied in the last step either way
        let st = if self.sensor.delay {
            self.prev_state
        } else {
            now
        };
        let mut enc = self.scenario.encoder;
        if self.sensor.encoder_noise_scale != 1.0 {
            enc.angle_noise_counts *= self.sensor.encoder_noise_scale;
            enc.rate_noise_rad_s *= self.sensor.encoder_noise_scale;
        }
        *out = EncoderSample::ZERO;
        out.header = FrameHeader::new(
            FrameKind::EncoderSample,
            self.session_id,
            self.seq,
            t_mono_ns,
            self.config_hash,
        );
        out.n_cables = self.n as u32;
        out.drive_state = self.state as u32;
        if enc.measure_tension {
            out.header.flags |= FLAG_TENSION_MEASURED;
        }
        for i in 0..self.n {
            if self.counterweight[i] {
                // no encoder, no motor: the slot says "nothing measured"
                out.angle_rad[i] = 0.0;
                out.rate_rad_s[i] = 0.0;
                out.tension_n[i] = f64::NAN;
                out.torque_nm[i] = 0.0;
                continue;
            }
            let q = self.rad_per_count[i];
            let noisy = st.beta_rad[i] + enc.angle_noise_counts * q * gauss(&mut self.rng);
            out.angle_rad[i] = (noisy / q).round() * q;
            out.rate_rad_s[i] = st.beta_rate_rad_s[i] + enc.rate_noise_rad_s * gauss(&mut self.rng);
            out.tension_n[i] = if enc.measure_tension {
                st.tension_n[i] + enc.tension_noise_n * gauss(&mut self.rng)
            } else {
                f64::NAN
            };
            out.torque_nm[i] = now.motor_torque_nm[i];
            let sd = self.sensor.torque_noise_nm[i];
            if sd > 0.0 {
                out.torque_nm[i] += sd * gauss(&mut self.sensor.rng);
            }
        }
        for slot in &mut self.faults.bad {
            let Some(b) = slot else { continue };
            let i = b.cable;
            match b.field {
                SampleField::Angle => out.angle_rad[i] = bad(b.value, out.angle_rad[i]),
                SampleField::Rate => out.rate_rad_s[i] = bad(b.value, out.rate_rad_s[i]),
                SampleField::Tension => out.tension_n[i] = bad(b.value, out.tension_n[i]),
                SampleField::Torque => out.torque_nm[i] = bad(b.value, out.torque_nm[i]),
                SampleField::TimeNs => {
                    // only `step:X` (s) is accepted for the timestamp (scenario validation)
                    if let BadValue::Step(d) = b.value {
                        let ns = (d * 1e9).round() as i64; // saturating cast
                        out.header.t_mono_ns = out.header.t_mono_ns.saturating_add_signed(ns);
                    }
                }
            }
            b.left -= 1;
            if b.left == 0 {
                *slot = None;
            }
        }
        if self.faults.wrong_hash_left > 0 {
            self.faults.wrong_hash_left -= 1;
            out.header.config_hash = !self.config_hash;
        }
        out.seal();
        if self.faults.flip_left > 0 {
            self.faults.flip_left -= 1;
            // flip one angle bit after sealing: the CRC no longer matches
            out.angle_rad[0] = f64::from_bits(out.angle_rad[0].to_bits() ^ (1 << 20));
        }
    }
}
