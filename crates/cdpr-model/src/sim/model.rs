//! Right-hand side of the simulator ODE: cable forces (unilateral, elastic)
//! and the state derivative for RK4. See the parent module for the model.

use super::{B, BD, MAX_CABLES, NS, P, Q, Simulator, State, V, W};
use crate::robot::MotionType;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

impl Simulator {
    pub(super) fn quat(&self) -> UnitQuaternion<f64> {
        let x = &self.x;
        UnitQuaternion::new_unchecked(Quaternion::new(x[Q], x[Q + 1], x[Q + 2], x[Q + 3]))
    }

    pub(super) fn unwound(&self, x: &State, i: usize) -> f64 {
        (self.rest[i] - self.cables[i].winch.drum_radius_m * x[B + i]).max(1e-9)
    }

    pub(super) fn refresh_outputs(&mut self) {
        let x = self.x;
        let mut f = [0.0; MAX_CABLES];
        let _ = self.cable_forces(&x, &mut f);
    }

    /// Tensions (into self.tension / self.length) and drum forces `f` at state `x`;
    /// returns (force, moment) on the platform.
    pub(super) fn cable_forces(
        &mut self,
        x: &State,
        f: &mut [f64; MAX_CABLES],
    ) -> (Vector3<f64>, Vector3<f64>) {
        let p = Vector3::new(x[P], x[P + 1], x[P + 2]);
        let v = Vector3::new(x[V], x[V + 1], x[V + 2]);
        let w = Vector3::new(x[W], x[W + 1], x[W + 2]);
        let q = UnitQuaternion::new_unchecked(Quaternion::new(x[Q], x[Q + 1], x[Q + 2], x[Q + 3]));
        let rot = q.to_rotation_matrix().into_inner();
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        for i in 0..self.m {
            let c = self.cables[i];
            let rho = rot * c.attach;
            let s = c.anchor - p - rho;
            let l = s.norm();
            self.length[i] = l;
            f[i] = 0.0;
            self.tension[i] = 0.0;
            self.ldot[i] = 0.0;
            if self.broken[i] || l <= 1e-12 {
                continue;
            }
            let u = s / l;
            let ldot = -u.dot(&(v + w.cross(&rho)));
            self.ldot[i] = ldot;
            if self.ideal {
                let tau = self.ideal_tension[i].max(0.0);
                self.tension[i] = tau;
                force += u * tau;
                moment += rho.cross(&(u * tau));
                continue;
            }
            let lu = self.unwound(x, i);
            let e = l - lu;
            if e <= 0.0 {
                continue;
            }
            let edot = ldot + c.winch.drum_radius_m * x[BD + i];
            let tau = (c.ea * e / lu + c.axial_d * edot / lu).max(0.0);
            self.tension[i] = tau;
            f[i] = tau + c.ea * e * e / (2.0 * lu * lu);
            force += u * tau;
            moment += rho.cross(&(u * tau));
        }
        (force, moment)
    }

    pub(super) fn deriv(&mut self, x: &State) -> State {
        let mut d: State = [0.0; NS];
        let mut f = [0.0; MAX_CABLES];
        let (force, moment) = self.cable_forces(x, &mut f);
        let mut a = force / self.mass + self.gravity;
        let w = Vector3::new(x[W], x[W + 1], x[W + 2]);
        let q = Quaternion::new(x[Q], x[Q + 1], x[Q + 2], x[Q + 3]);
        let mut wdot = Vector3::zeros();
        match self.motion {
            MotionType::PlanarPointMass => a.z = 0.0,
            MotionType::SpatialPointMass => {}
            MotionType::PlanarRigidBody => {
                a.z = 0.0;
                wdot.z = moment.z / self.inertia_p[(2, 2)];
            }
            MotionType::SpatialRigidBody => {
                let rot = UnitQuaternion::new_unchecked(q)
                    .to_rotation_matrix()
                    .into_inner();
                let iw = rot * self.inertia_p * rot.transpose();
                let rhs = moment - w.cross(&(iw * w));
                if let Some(inv) = iw.try_inverse() {
                    wdot = inv * rhs;
                }
            }
        }
        d[P..P + 3].copy_from_slice(&x[V..V + 3]);
        let qd = Quaternion::new(0.0, w.x, w.y, w.z) * q * 0.5;
        d[Q..Q + 4].copy_from_slice(&[qd.w, qd.i, qd.j, qd.k]);
        d[V..V + 3].copy_from_slice(a.as_slice());
        d[W..W + 3].copy_from_slice(wdot.as_slice());
        for i in 0..self.m {
            let c = self.cables[i];
            if self.ideal && !self.broken[i] {
                d[B + i] = c.winch.drum_rate_rad_s(self.ldot[i]);
                continue;
            }
            d[B + i] = x[BD + i];
            // the drum ODE: 2.10 solved for beta_dd, with the drum-side force f
            d[BD + i] = c
                .winch
                .drum_acceleration_rad_s2(self.torque[i], f[i], x[BD + i]);
        }
        d
    }
}

pub(super) fn axpy(x: &State, h: f64, k: &State) -> State {
    let mut out = *x;
    for i in 0..NS {
        out[i] += h * k[i];
    }
    out
}
