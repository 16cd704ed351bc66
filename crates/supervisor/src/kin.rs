//! Stage 2 and 6 helpers: the core's workspaces of the cdpr-model kernel (no kinematics of its
//! own). Forward kinematics by [`cdpr_model::fk::LmSolver`] warm-started from the last pose
//! (the closed form [`cdpr_model::fk::closed_form_fk`] when exactly dof point-mass cables are
//! trusted), the twist from the cable length rates by
//! [`cdpr_model::kinematics::twist_from_length_rates`], leave-one-out residuals by
//! [`cdpr_model::fk::LeaveOneOutSolver`], inverse kinematics and the structure matrix by
//! [`cdpr_model::kinematics::Kinematics`], pulley accelerations by
//! [`cdpr_model::kinematics::Jacobian`], tension distribution by
//! [`cdpr_model::tension::TensionDistributor`], the rigid-body platform dynamics by
//! [`cdpr_model::dynamics::Dynamics`] and the winch equation by
//! [`cdpr_model::winch::Winch`]. Everything is allocated in [`Kernel::new`]; the per-cycle
//! calls do not allocate.

use cdpr_model::dynamics::Dynamics;
use cdpr_model::fk::{FkStatus, LeaveOneOutSolver, LmOptions, LmSolver, closed_form_fk};
use cdpr_model::kinematics::{Jacobian, Kinematics};
use cdpr_model::tension::TensionDistributor;
use cdpr_model::winch::{Winch, winches};
use cdpr_model::{MAX_CABLES, MAX_DOF, Robot};
use nalgebra::Vector3;

use crate::error::SupervisorError;

/// Bit mask selecting cables (bit i = cable i).
pub type CableMask = u16;

/// Mask with the first `n` cables set.
pub fn full_mask(n: usize) -> CableMask {
    if n >= 16 { u16::MAX } else { (1u16 << n) - 1 }
}

/// `true` when cable `i` is in `mask`.
pub(crate) fn in_mask(mask: CableMask, i: usize) -> bool {
    mask & (1u16 << i) != 0
}

/// Iterations of the per-cycle least-squares solves warm-started from the last estimate
/// (converged in 2-3 from there; the step tolerance ends them earlier).
pub(crate) const WARM_ITERATIONS: usize = 4;
/// Initial damping of the warm-started per-cycle estimate (at most [`WARM_ITERATIONS`]):
/// from the last estimate (about 1 mm away at 1 kHz) the LM default 1e-3 took one more
/// iteration than Gauss-Newton (3 against 2 to the step tolerance on the prototypes, the
/// planar square, the stadium and the cube; the pose within 1e-10 m either way); the
/// cold start keeps the default, and the damping still grows tenfold on a rejected step.
pub(crate) const WARM_INITIAL_LAMBDA: f64 = 1e-6;
/// Iterations of the cold-start solve (no estimate yet, from the collision-box centre).
pub(crate) const COLD_ITERATIONS: usize = 40;
/// Iterations of the detector's fits (full set, leave-one-out, reel-in deficit), warm-started
/// from the current estimate.
pub(crate) const CHECK_ITERATIONS: usize = 3;

fn lm_options(max_iterations: usize) -> LmOptions {
    LmOptions {
        max_iterations,
        step_tolerance: 1e-10,
        ..LmOptions::default()
    }
}

/// Result of one forward-kinematics solve.
#[derive(Debug, Clone, Copy)]
pub struct FkResult {
    /// Pose (first dof entries), see `cdpr_model::MotionType`.
    pub pose: [f64; MAX_DOF],
    /// RMS length residual over the masked cables, m.
    pub rms_residual_m: f64,
    /// `false` when the solve was degenerate or the result not finite.
    pub ok: bool,
}

/// The cdpr-model workspaces of one robot.
#[derive(Debug, Clone)]
pub struct Kernel {
    robot: Robot,
    dof: usize,
    n_cables: usize,
    /// Kinematics at the current estimate (lengths, unit vectors, structure matrix).
    pub(crate) kin: Kinematics,
    /// Kinematics for planning queries (hold checks), so the estimate's is kept.
    pub(crate) kin_plan: Kinematics,
    /// Jacobian and its derivative at the current estimate.
    pub(crate) jac: Jacobian,
    lm: LmSolver,
    lm_check: LmSolver,
    loo: LeaveOneOutSolver,
    /// Tension distribution workspace (dof x m).
    pub(crate) dist: TensionDistributor,
    /// Platform dynamics (mass matrix, bias wrench) of rigid bodies at the estimate.
    pub(crate) dynamics: Dynamics,
    /// The winches in cable order.
    pub(crate) winches: [Winch; MAX_CABLES],
    /// Cable lengths at pulley angle zero (the home pose), m: `L = L0 - r beta` (2.2a).
    pub(crate) length_at_zero_angle_m: [f64; MAX_CABLES],
}

impl Kernel {
    /// Builds every workspace for `robot` (allocates here only).
    ///
    /// # Errors
    /// [`SupervisorError::Model`] when the robot's size does not fit the distributor.
    pub fn new(robot: &Robot) -> Result<Self, SupervisorError> {
        let dof = robot.dof();
        let n_cables = robot.n_cables();
        let mut home = Kinematics::new(robot);
        home.update(robot.home_pose())?;
        let mut l0 = [0.0; MAX_CABLES];
        l0[..n_cables].copy_from_slice(home.lengths_m());
        Ok(Self {
            robot: robot.clone(),
            dof,
            n_cables,
            kin: home.clone(),
            kin_plan: home,
            jac: Jacobian::new(robot),
            lm: LmSolver::with_options(
                robot,
                LmOptions {
                    initial_lambda: WARM_INITIAL_LAMBDA,
                    ..lm_options(WARM_ITERATIONS)
                },
            ),
            lm_check: LmSolver::with_options(robot, lm_options(CHECK_ITERATIONS)),
            loo: LeaveOneOutSolver::with_options(robot, lm_options(CHECK_ITERATIONS)),
            dist: TensionDistributor::new(dof, n_cables)?,
            dynamics: Dynamics::new(robot),
            winches: winches(robot),
            length_at_zero_angle_m: l0,
        })
    }

    /// The validated robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Forward kinematics from `lengths_m` over the cables in `mask`, from `x0` (first dof
    /// entries) with at most `max_iterations` LM iterations; the closed form when exactly dof
    /// point-mass cables are in the mask (branch nearest `x0`). Leaves the estimate's
    /// kinematics ([`Kernel::kin`]) alone: the caller moves it when it accepts the pose.
    pub(crate) fn estimate_pose(
        &mut self,
        lengths_m: &[f64; MAX_CABLES],
        mask: CableMask,
        x0: &[f64; MAX_DOF],
        max_iterations: usize,
    ) -> FkResult {
        let (n, m) = (self.dof, self.n_cables);
        let mask = mask & full_mask(m);
        let mut out = FkResult {
            pose: *x0,
            rms_residual_m: f64::NAN,
            ok: false,
        };
        if mask.count_ones() as usize == n && !self.robot.motion().is_rigid() {
            let mut idx = [0usize; MAX_DOF];
            for (c, i) in (0..m).filter(|&i| in_mask(mask, i)).enumerate() {
                idx[c] = i;
            }
            let hint = Vector3::new(x0[0], x0[1], if n == 3 { x0[2] } else { 0.0 });
            let r = closed_form_fk(&self.robot, &idx[..n], &lengths_m[..m], Some(&hint));
            if matches!(
                r.status,
                FkStatus::Solved | FkStatus::Ambiguous | FkStatus::OutsideBox
            ) {
                out.pose[..n].copy_from_slice(&r.position_in_world.as_slice()[..n]);
                if self.kin_plan.update(&out.pose[..n]).is_ok() {
                    out.rms_residual_m = rms(&self.kin_plan, lengths_m, mask);
                    out.ok = out.pose[..n].iter().all(|v| v.is_finite());
                }
                return out;
            }
        }
        let mut opts = self.lm.options();
        let lambda = if max_iterations <= WARM_ITERATIONS {
            WARM_INITIAL_LAMBDA
        } else {
            LmOptions::default().initial_lambda
        };
        // both values are set only here, from these constants: exact comparison is the intent
        if opts.max_iterations != max_iterations
            || opts.initial_lambda.to_bits() != lambda.to_bits()
        {
            opts.max_iterations = max_iterations;
            opts.initial_lambda = lambda;
            self.lm.set_options(opts);
        }
        // the pose alone: the estimate never reads the solver's kinematics
        if let Ok(rep) =
            self.lm
                .solve_pose_only(&lengths_m[..m], mask, &x0[..n], &mut out.pose[..n])
        {
            out.rms_residual_m = rep.residual_rms_m;
            out.ok =
                rep.status != FkStatus::Degenerate && out.pose[..n].iter().all(|v| v.is_finite());
        }
        out
    }

    /// The detector's least-squares fit over `mask` from the pose `x0` (the current
    /// estimate), [`CHECK_ITERATIONS`] iterations. Returns the RMS residual, m, and the length
    /// the fitted pose gives cable `predict` (m; NaN when the fit fails).
    pub(crate) fn check_fit(
        &mut self,
        lengths_m: &[f64; MAX_CABLES],
        mask: CableMask,
        x0: &[f64; MAX_DOF],
        predict: usize,
    ) -> (f64, f64, bool) {
        let (n, m) = (self.dof, self.n_cables);
        let mut x = [0.0; MAX_DOF];
        match self
            .lm_check
            .solve(&lengths_m[..m], mask, &x0[..n], &mut x[..n])
        {
            Ok(rep) => {
                let ok = rep.status != FkStatus::Degenerate && x[..n].iter().all(|v| v.is_finite());
                let l = self
                    .lm_check
                    .kinematics()
                    .lengths_m()
                    .get(predict)
                    .copied()
                    .unwrap_or(f64::NAN);
                (rep.residual_rms_m, l, ok)
            }
            Err(_) => (f64::NAN, f64::NAN, false),
        }
    }

    /// Leave-one-out fits over `active` from `x0`: the RMS residual of the fit without each
    /// active cable into `fit_rms_m` (NaN for the others), m.
    pub(crate) fn leave_one_out(
        &mut self,
        lengths_m: &[f64; MAX_CABLES],
        active: CableMask,
        x0: &[f64; MAX_DOF],
        fit_rms_m: &mut [f64; MAX_CABLES],
    ) {
        let (n, m) = (self.dof, self.n_cables);
        *fit_rms_m = [f64::NAN; MAX_CABLES];
        if let Ok(r) = self.loo.evaluate_over(&lengths_m[..m], active, &x0[..n]) {
            for k in 0..m {
                if in_mask(active, k) && r.status[k] != FkStatus::Degenerate {
                    fit_rms_m[k] = r.fit_rms_m[k];
                }
            }
        }
    }
}

/// RMS length residual of `kin` against `lengths_m` over `mask`, m.
fn rms(kin: &Kinematics, lengths_m: &[f64; MAX_CABLES], mask: CableMask) -> f64 {
    let mut ss = 0.0;
    let mut count = 0usize;
    for (i, l) in kin.lengths_m().iter().enumerate() {
        if in_mask(mask, i) {
            let r = l - lengths_m[i];
            ss += r * r;
            count += 1;
        }
    }
    if count > 0 {
        (ss / count as f64).sqrt()
    } else {
        f64::NAN
    }
}
