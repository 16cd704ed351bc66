//! The planner: failure state in, verified recovery plan (or a status saying why not) out.

use crate::ellipse::Ellipse;
use crate::error::EllipseError;
use crate::gamma::{Polygon, gamma_polygon};
use crate::geometry::{Canonical, EllipseGeometry};
use crate::limits::{Limits, OmegaRange, omega_range, v_f_max};
use crate::plan::{BrakeSegment, EllipsePlan, tensions_canonical};
use crate::status::PlanStatus;
use crate::strategies::{Ctx, Landing, SearchSettings, Strategy};
use crate::verify::{VerifyBounds, VerifyReport, verify_plan};

/// Planner settings (tuning knobs; geometry and limits come from the robot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerSettings {
    /// `kappa` in `cos(beta_max) = kappa m g / tau_max`: 1 reproduces (5.38)-(5.39) (spatial),
    /// 2 reproduces (6.62) (planar prototype).
    pub cos_beta_factor: f64,
    /// Search tuning.
    pub search: SearchSettings,
    /// Grid step of the exact verification run before a plan is returned, s (<= 1 ms).
    pub verify_dt_s: f64,
    /// Time step of the braking-transition scan, s.
    pub brake_scan_dt_s: f64,
    /// Longest braking transition tried, s.
    pub brake_max_s: f64,
    /// Longest ellipse duration accepted, s (a landing whose conservative `T` exceeds it is
    /// answered `NoFiniteTime`; `INFINITY` in the thesis defaults).
    pub max_duration_s: f64,
}

impl PlannerSettings {
    /// Thesis defaults: `kappa = 1` spatial, `kappa = 2` planar; 1 ms verification.
    pub fn thesis(planar: bool) -> Self {
        Self {
            cos_beta_factor: if planar { 2.0 } else { 1.0 },
            search: SearchSettings::default(),
            verify_dt_s: 1e-3,
            brake_scan_dt_s: 0.02,
            brake_max_s: 5.0,
            max_duration_s: f64::INFINITY,
        }
    }
}

/// Failure state **when detected** (after any detection delay), world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailureState {
    /// Position at detection, m.
    pub position_in_world: [f64; 3],
    /// Velocity at detection, m/s.
    pub velocity_in_world: [f64; 3],
}

/// Outcome of a landing selection (thesis method, no verification).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandingOutcome {
    /// `Feasible` or why not.
    pub status: PlanStatus,
    /// Landing point in world, m (NaN if infeasible).
    pub landing_in_world: [f64; 3],
    /// Conservative minimum time (5.27), s (infinite if infeasible).
    pub t_min_s: f64,
}

/// Outcome of a verified planning request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanOutcome {
    /// `Feasible` only if `plan` passed exact verification.
    pub status: PlanStatus,
    /// The verified plan (present iff `status == Feasible`).
    pub plan: Option<EllipsePlan>,
    /// Verification report of the returned (or last rejected) plan.
    pub report: Option<VerifyReport>,
}

/// Elliptical recovery planner for one robot and one broken cable. Construction validates and
/// precomputes; the selection calls do not allocate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipsePlanner {
    geo: EllipseGeometry,
    canon: Canonical,
    lim: Limits,
    set: PlannerSettings,
}

impl EllipsePlanner {
    /// Build the planner.
    ///
    /// # Errors
    /// Invalid geometry (see [`Canonical::new`]) or `tau_max` too small for `kappa`
    /// (`cos(beta_max) >= 1`).
    pub fn new(geo: EllipseGeometry, set: PlannerSettings) -> Result<Self, EllipseError> {
        let canon = Canonical::new(&geo)?;
        if !(set.max_duration_s > 0.0) {
            return Err(EllipseError::InvalidParameter {
                name: "max_duration_s",
                value: set.max_duration_s,
                reason: "must be > 0",
            });
        }
        if !(set.cos_beta_factor > 0.0) || !(set.verify_dt_s > 0.0) {
            return Err(EllipseError::InvalidParameter {
                name: "cos_beta_factor/verify_dt_s",
                value: set.cos_beta_factor.min(set.verify_dt_s),
                reason: "must be > 0",
            });
        }
        let lim = Limits::new(
            &canon,
            geo.tension_min_n,
            geo.tension_max_n,
            set.cos_beta_factor,
        )
        .ok_or(EllipseError::InvalidParameter {
            name: "tension_max_n",
            value: geo.tension_max_n,
            reason: "kappa m g / tau_max must be < 1 and z_max above the floor",
        })?;
        Ok(Self {
            geo,
            canon,
            lim,
            set,
        })
    }

    /// The geometry given at construction.
    pub fn geometry(&self) -> &EllipseGeometry {
        &self.geo
    }
    /// The canonical frame.
    pub fn canonical(&self) -> &Canonical {
        &self.canon
    }
    /// Derived limits.
    pub fn limits(&self) -> &Limits {
        &self.lim
    }
    /// Settings.
    pub fn settings(&self) -> &PlannerSettings {
        &self.set
    }

    /// `z_max` (5.39 / 6.62) as a world vertical coordinate (z spatial, y planar), m.
    pub fn z_max_in_world(&self) -> f64 {
        self.canon.to_world([0.0, 0.0, self.lim.z_max])[if self.canon.planar { 1 } else { 2 }]
    }

    /// Exact-verification bounds (the geometry's tension window).
    pub fn verify_bounds(&self) -> VerifyBounds {
        VerifyBounds {
            tension_min_n: self.geo.tension_min_n,
            tension_max_n: self.geo.tension_max_n,
        }
    }

    fn canon_state(&self, s: &FailureState) -> ([f64; 3], [f64; 3]) {
        (
            self.canon.to_canonical(s.position_in_world),
            self.canon.vec_to_canonical(s.velocity_in_world),
        )
    }

    /// Window of `omega_n^2` (5.33) for the state, or why it is empty.
    pub fn omega_range(&self, s: &FailureState) -> Result<OmegaRange, PlanStatus> {
        let (p, v) = self.canon_state(s);
        omega_range(&self.canon, &self.lim, p, v)
    }

    /// `v_f,max` (5.34) at a world point, m/s (0 outside the box below `z_max`).
    pub fn max_failure_speed_m_s(&self, p_world: [f64; 3]) -> f64 {
        v_f_max(&self.canon, &self.lim, self.canon.to_canonical(p_world))
    }

    /// `Gamma(omega)` (canonical `x_c, y_c`; spatial case) for the state.
    pub fn landing_region(&self, s: &FailureState, omega: f64) -> Polygon {
        let (p, v) = self.canon_state(s);
        gamma_polygon(&self.canon, &self.lim, p, v, omega)
    }

    fn ctx(&self, p: [f64; 3], v: [f64; 3]) -> Result<Ctx<'_>, PlanStatus> {
        let range = omega_range(&self.canon, &self.lim, p, v)?;
        Ok(Ctx {
            canon: &self.canon,
            lim: &self.lim,
            pf: p,
            vf: v,
            range,
            set: self.set.search,
        })
    }

    /// Landing selection in canonical coordinates (no verification). Allocation-free.
    pub fn select_canonical(
        &self,
        p: [f64; 3],
        v: [f64; 3],
        strategy: Strategy,
    ) -> Result<Landing, PlanStatus> {
        let ctx = self.ctx(p, v)?;
        match strategy {
            Strategy::Barycenter => ctx.barycenter(),
            Strategy::Heuristic => ctx.heuristic(),
            Strategy::ThreeVar => {
                let seeds = [ctx.heuristic(), ctx.barycenter()];
                let mut buf = [Landing {
                    pc: [0.0; 3],
                    t_min_s: f64::INFINITY,
                }; 2];
                let mut n = 0;
                for l in seeds.iter().flatten() {
                    buf[n] = *l;
                    n += 1;
                }
                ctx.three_var(&buf[..n])
            }
        }
    }

    /// 3-variable selection reusing already computed seeds (e.g. the heuristic and barycenter
    /// results for the same state). Allocation-free.
    pub fn select_three_var_seeded(
        &self,
        p: [f64; 3],
        v: [f64; 3],
        seeds: &[Landing],
    ) -> Result<Landing, PlanStatus> {
        self.ctx(p, v)?.three_var(seeds)
    }

    /// Landing selection (thesis 5.4), world coordinates, no verification.
    pub fn select_landing(&self, s: &FailureState, strategy: Strategy) -> LandingOutcome {
        let (p, v) = self.canon_state(s);
        match self.select_canonical(p, v, strategy) {
            Ok(l) => LandingOutcome {
                status: PlanStatus::Feasible,
                landing_in_world: self.canon.to_world(l.pc),
                t_min_s: l.t_min_s,
            },
            Err(st) => LandingOutcome {
                status: st,
                landing_in_world: [f64::NAN; 3],
                t_min_s: f64::INFINITY,
            },
        }
    }

    /// The plan for a canonical landing (no verification).
    pub fn plan_from_landing(
        &self,
        p: [f64; 3],
        v: [f64; 3],
        l: &Landing,
        brake: Option<BrakeSegment>,
    ) -> Option<EllipsePlan> {
        let omega = self.canon.omega_sq_at(l.pc)?.sqrt();
        let e = Ellipse::through_omega(p, v, l.pc, omega, l.t_min_s)?;
        Some(EllipsePlan::new(self.canon, brake, e, self.geo.n_cables))
    }

    /// Plan, verify exactly on `verify_dt_s`, and fall back to a braking transition when the
    /// state is too fast for any ellipse (`SpeedTooHigh`). A returned plan always passed
    /// verification.
    pub fn plan(&self, s: &FailureState, strategy: Strategy) -> PlanOutcome {
        let (p, v) = self.canon_state(s);
        match self.select_canonical(p, v, strategy) {
            Ok(l) => self.verified(p, v, &l, None),
            Err(PlanStatus::SpeedTooHigh) => self.plan_transition(p, v, strategy),
            Err(st) => PlanOutcome {
                status: st,
                plan: None,
                report: None,
            },
        }
    }

    fn verified(
        &self,
        p: [f64; 3],
        v: [f64; 3],
        l: &Landing,
        brake: Option<BrakeSegment>,
    ) -> PlanOutcome {
        let plan = (l.t_min_s <= self.set.max_duration_s)
            .then(|| self.plan_from_landing(p, v, l, brake))
            .flatten();
        let Some(plan) = plan else {
            return PlanOutcome {
                status: PlanStatus::NoFiniteTime,
                plan: None,
                report: None,
            };
        };
        let rep = verify_plan(&plan, &self.verify_bounds(), self.set.verify_dt_s);
        if rep.pass {
            PlanOutcome {
                status: PlanStatus::Feasible,
                plan: Some(plan),
                report: Some(rep),
            }
        } else {
            PlanOutcome {
                status: PlanStatus::VerificationFailed,
                plan: None,
                report: Some(rep),
            }
        }
    }

    /// Window `[kappa_lo, kappa_hi]` of decelerations (m/s^2) along `-v_hat` with tensions in
    /// bounds at `p` (tensions are affine in `kappa`, so the window is exact); `(0, 0)` if empty.
    fn brake_window(&self, p: [f64; 3], vhat: [f64; 3]) -> (f64, f64) {
        let (Some(t0), Some(t1)) = (
            tensions_canonical(&self.canon, p, [0.0; 3]),
            tensions_canonical(&self.canon, p, [-vhat[0], -vhat[1], -vhat[2]]),
        ) else {
            return (0.0, 0.0);
        };
        // tensions_canonical is linear in a plus the gravity part: tau(k) = t0 + k (t1 - t0)
        let (lo, hi) = (self.geo.tension_min_n, self.geo.tension_max_n);
        let (mut kl, mut kh) = (0.0_f64, f64::INFINITY);
        for j in 0..self.canon.n_active {
            let d = t1[j] - t0[j];
            let (a, b) = ((lo - t0[j]), (hi - t0[j]));
            if d.abs() < 1e-12 {
                if t0[j] < lo || t0[j] > hi {
                    return (0.0, 0.0);
                }
            } else if d > 0.0 {
                kl = kl.max(a / d);
                kh = kh.min(b / d);
            } else {
                kl = kl.max(b / d);
                kh = kh.min(a / d);
            }
        }
        if kh >= kl && kh > 0.0 {
            (kl, kh)
        } else {
            (0.0, 0.0)
        }
    }

    /// Beyond the thesis: brake at constant deceleration along `-v` (inside the exact feasible
    /// window at the start, at 0.8, 0.56, ... of its width), scanning for the first state from which
    /// an ellipse exists; the combined plan is verified.
    fn plan_transition(&self, p: [f64; 3], v: [f64; 3], strategy: Strategy) -> PlanOutcome {
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let mut last = PlanOutcome {
            status: PlanStatus::TransitionFailed,
            plan: None,
            report: None,
        };
        if !(speed > 0.0) {
            return last;
        }
        let vhat = [v[0] / speed, v[1] / speed, v[2] / speed];
        let (klo, khi) = self.brake_window(p, vhat);
        if !(khi > 0.0) {
            return last;
        }
        let mut scale = 0.8;
        for _ in 0..4 {
            let k = (klo + (khi - klo) * scale).min(3.0 * self.canon.g).max(klo);
            let a = [-k * vhat[0], -k * vhat[1], -k * vhat[2]];
            let t_stop = (speed / k).min(self.set.brake_max_s);
            let n = (t_stop / self.set.brake_scan_dt_s).ceil() as usize;
            for i in 1..=n {
                let tb = (i as f64 * self.set.brake_scan_dt_s).min(t_stop);
                let seg = BrakeSegment {
                    p0: p,
                    v0: v,
                    a,
                    duration_s: tb,
                };
                let (pb, vb, _) = seg.state(tb);
                if crate::limits::omega_range(&self.canon, &self.lim, pb, vb).is_err() {
                    continue;
                }
                if let Ok(l) = self.select_canonical(pb, vb, strategy) {
                    let out = self.verified(pb, vb, &l, Some(seg));
                    if out.status == PlanStatus::Feasible {
                        return out;
                    }
                    last = PlanOutcome {
                        status: PlanStatus::TransitionFailed,
                        plan: None,
                        report: out.report,
                    };
                    break;
                }
            }
            scale *= 0.7;
        }
        last
    }
}
