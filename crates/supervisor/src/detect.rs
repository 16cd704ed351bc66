//! Stage 3: break detection and isolation.
//!
//! Per cable, three residuals:
//! 1. tension estimated from the winch model (thesis 2.10) with the measured motor torque and the
//!    pulley rate and its finite-difference acceleration: `tau_hat = (T - I beta_dd - C beta_d) / r`.
//!    A broken cable carries no tension, so the motor torque goes into accelerating the drum
//!    (winch over-speed) and `tau_hat` collapses to ~0. A measured tension (when present) is used
//!    the same way (measured-tension drop);
//! 2. length-rate residual against the velocity estimated from the other cables;
//! 3. leave-one-out FK residual (redundancy >= 2): the fit without the broken cable is consistent,
//!    all others are not.
//!
//! 4. the same winch-model tension as a mean over the last `m` samples, `m` in
//!    [`WINDOWS`] (the momentum form of 2.10, no differentiated rate: over a window the drum
//!    equation integrates to `int T dt = I (beta_d(t) - beta_d(t - m dt)) + C int beta_d dt +
//!    r int tau dt`, so the mean tension over the window is
//!    `(sum_j T_j dt_j - I (beta_d,k - beta_d,k-m) - C sum_j (beta_d,j + beta_d,j-1) dt_j / 2) /
//!    (r sum_j dt_j)`). Its encoder-rate noise is `sqrt(2) sigma_rate I / (r m dt)`, `m` times
//!    below the one-sample estimate: on `stadium_camera` (`I / r = 13 kg m`) the one-sample
//!    estimate has ~38 N of noise at 0.002 rad/s of rate noise, as much as a lightly loaded
//!    cable carries, while the 16-sample mean has ~2.4 N. See `docs/detection.md`.
//!
//! 5. length-rate consistency in nominal flight (a free drum spun up by the drive's torque reels
//!    in faster than the other cables' geometry allows): the residual of each cable against
//!    the twist fitted to the others, named only when exactly one candidate's winch band
//!    admits a slack cable (or one ranks clearly first), else reported undecided (alarm).
//!    Rigid bodies (elastic cables) take the residuals of the stretch-corrected rates
//!    `L_u_dot + c L tau_dot / EA` (`tau_dot` from the windowed winch estimates: the 8-sample
//!    mean against the 16-sample one) through the parity projector `P = I - S^T (S S^T)^-1 S`,
//!    `f_j = (P L_dot)_j / P_jj`, each tolerating the stretch band
//!    `h sum_k |P_jk| |L_k tau_dot_k / EA_k| / P_jj` on top of `GEO_SIGMA_FACTOR` of its own
//!    nominal mean absolute deviation (floor `GEO_FLOOR_M_S`): `c`, `h` are the midpoint and
//!    half-width of `1 / s` over the declared EA scale range `s` in [`EA_SCALE_MIN`,
//!    `EA_SCALE_MAX`] (the band bounds the residual of any intact plant in that range, unit
//!    test `rigid_parity_isolates_a_reel_in_and_bounds_the_stretch_rates`; the deviation
//!    covers the encoder, torque and tension-rate noise as measured in flight). A rigid
//!    candidate must also be outside its own band and explain the parity vector
//!    ([`RIGID_EXPLAINED_MIN`]): with 8 cables on 6 DOF the parity space is 2-D and cables
//!    whose fault directions are collinear there are told apart by the winch band alone.
//!
//! A cable votes when its tension estimate (or measurement) is below
//! `max(slack_fraction * tension_min_n, slack_floor_n)`, or when it is the unique consistent
//! leave-one-out exclusion while the full fit is inconsistent. `debounce_cycles` consecutive votes
//! declare `Break(i)`.
//!
//! Second break (SUP-REQ-022): during a recovery or hold the guard commands the tensions
//! itself. When the other trusted cables fix the position (at least `dof` of them), a cable
//! votes when its estimate falls below `slack_fraction` of the tension the guard commanded, and
//! `Break(i)` is declared after [`SETTLED_RECOVERY_DEBOUNCE_CYCLES`] votes once the winch
//! over-speed is confirmed: the drum has wound in [`REEL_IN_GROWTH_M`] more cable than the
//! anchor-platform distance from the other cables allows since the cable started voting (a
//! slack but intact cable pays out instead). Otherwise (e.g. a spatial point mass left with
//! exactly `dof` cables) the vote uses `min(mean, commanded)` and `recovery_debounce_cycles`.

use cdpr_model::kinematics::twist_from_length_rates;
use cdpr_model::winch::Winch;

use crate::frame::Sample;
use crate::kin::{CableMask, Kernel, full_mask, in_mask};
use crate::output::Residuals;
use crate::params::{MAX_CABLES, MAX_DOF, RobotParams, SupervisorConfig};

/// Largest sequence gap (periods) over which the finite-difference drum acceleration is used.
pub(crate) const MAX_ACCEL_GAP: u64 = 4;

/// Interval between two accepted samples, s: the sequence-number difference times the period
/// `period_s` when at most [`MAX_ACCEL_GAP`] samples apart (a drive whose host is late stamps
/// its samples late, its drum still advanced one period per sample), else the timestamps.
pub(crate) fn sample_interval_s(
    prev_seq: u64,
    prev_t_ns: u64,
    seq: u64,
    t_ns: u64,
    period_s: f64,
) -> f64 {
    let dseq = seq.saturating_sub(prev_seq);
    if (1..=MAX_ACCEL_GAP).contains(&dseq) {
        dseq as f64 * period_s
    } else {
        t_ns.saturating_sub(prev_t_ns) as f64 * 1e-9
    }
}

/// Lengths (samples) of the windows over which the winch-model tension is averaged
/// (residual 4 of the module docs). The longest bounds the declaration delay of a cut seen
/// only by it (its mean falls below `slack_fraction` of the level `1 - slack_fraction` of
/// the way through the window, plus the debounce: ~13 cycles); shorter windows decide
/// sooner when the drop is large against their noise.
pub(crate) const WINDOWS: [usize; 3] = [4, 8, 16];

/// Largest window, samples.
pub(crate) const MAX_WINDOW: usize = 16;

/// Samples of nominal statistics (running mean and mean absolute deviation of each windowed
/// estimate) before its votes count: until then the mean is a cumulative average and the
/// deviation not yet representative. About two time constants of the mean (1 / 0.02).
pub(crate) const WINDOW_WARMUP: u32 = 100;

/// A windowed estimate votes when it lies more than this many mean absolute deviations
/// (its own, measured in nominal flight: encoder noise, model mismatch and the real tension
/// variation around the 50 ms mean) below its level. For Gaussian noise the mean absolute
/// deviation is `sqrt(2 / pi) sigma ~ 0.8 sigma`, so 7.5 of them are 6 sigma: a one-sided
/// tail of 1e-9 per test. Windowed estimates are correlated over their window, so the
/// debounce does not multiply their tails; the factor alone is sized for < 1 false vote in
/// 10 armed hours per window and cable (3.6e7 cycles), see `docs/detection.md`.
pub(crate) const WINDOW_SIGMA_FACTOR: f64 = 7.5;

/// A windowed estimate is "slack" below this fraction of its level: the midpoint between the
/// intact hypothesis (the level) and the cut one (0 N), the decision boundary of two equal
/// noise distributions. Wider than `slack_fraction` (0.35) of the one-sample rule because a
/// model mismatch biases both hypotheses alike (a damping error `dC` by `dC beta_d / r`): the
/// drop of a cut is then the whole tension while the level includes the bias.
pub(crate) const WINDOW_SLACK_FRACTION: f64 = 0.5;

/// Drum rate below which the sign of the Coulomb friction is taken as unknown, rad/s (10 x
/// the largest shipped encoder-rate noise, 0.005 rad/s): at rest the friction holds anything
/// within its bound, either way.
pub(crate) const COULOMB_DEADBAND_RAD_S: f64 = 0.05;

/// Residual 5: a length-rate residual is inconsistent when it exceeds this many of its own
/// nominal mean absolute deviations (7.5 MAD ~ 6 sigma for Gaussian noise, as
/// [`WINDOW_SIGMA_FACTOR`]).
pub(crate) const GEO_SIGMA_FACTOR: f64 = 7.5;

/// Residual 5: smallest length-rate residual that counts as inconsistent, m/s (the rate
/// change of a cable stretched by its tension change: 1 mm/s at 1 kN/s on a 10 m cable of
/// EA = 1e7 N; well above the encoder-rate noise times the drum radius, ~2e-4 m/s).
pub(crate) const GEO_FLOOR_M_S: f64 = 5e-3;

/// Residual 5: weight of the exponential running mean of each rate residual (~50 ms, the
/// same as the windowed estimates; slower weights, 200 ms / 500 ms, named more cuts on
/// prototype_2dof_200n but raised false alarms on stadium_camera, 52-run campaigns).
pub(crate) const GEO_MEAN_WEIGHT: f64 = 0.02;

/// Residual 5: weight of the running mean absolute deviation (~100 ms).
pub(crate) const GEO_DEV_WEIGHT: f64 = 0.01;

/// Residual 5: consecutive cycles the length rates must be inconsistent before a candidate
/// votes (then `debounce_cycles` of votes declare). 4 cycles (with a drop score of 7.5 for a
/// single candidate) kept the nominal million-cycle lockstep campaign free of false alarms
/// before the bounded freeze (`GEO_FREEZE_MAX_CYCLES`) fixed its cause, but made the cuts of
/// the nominal CI campaign name the wrong cable (4 of 100); 1 passes both.
pub(crate) const GEO_PERSIST_CYCLES: u32 = 1;

/// Residual 5: longest run of inconsistent length rates over which the nominal statistics
/// (rate-residual mean and deviation, tension levels) stay frozen, cycles (50 ms: a free drum
/// is named within ~10 ms; frozen for good, the statistics of a plant whose rates stay
/// inconsistent, e.g. a slack intact cable, drifted from its flight and a cable unloading
/// towards its lower bound was named broken in the nominal lockstep campaign).
pub(crate) const GEO_FREEZE_MAX_CYCLES: u32 = 50;

/// Residual 5 with one candidate: its drop score (windowed estimate below its level, in its
/// own mean absolute deviations) must exceed this. 0: one loaded candidate that reels in and
/// admits a slack cable is named (7.5 missed cuts of free drums with a large inertia, whose
/// estimate drops by only `1 / s_I` of the tension, see `GEO_PERSIST_CYCLES`).
pub(crate) const GEO_MIN_DROP_SCORE: f64 = 0.0;

/// Residual 5: drop score (windowed estimate below its level, in its own mean absolute
/// deviations) a lightly loaded candidate needs (7.5: the score that kept intact
/// prototype_2dof cables unloading towards their lower bound from being named, see the history
/// of `GEO_MIN_DROP_SCORE`).
pub(crate) const GEO_UNLOADED_DROP_SCORE: f64 = 7.5;

/// Residual 5 with several candidate cables: the best-ranked one is named only when its drop
/// score (windowed estimate below its level, in its own mean absolute deviations) exceeds
/// this ...
pub(crate) const GEO_RANK_MIN_SCORE: f64 = 7.5;

/// ... and this multiple of the second best's (else the detector cannot tell and does not
/// vote).
pub(crate) const GEO_RANK_RATIO: f64 = 2.0;

/// Consecutive cycles of inconsistent length rates without a cable to name after which the
/// detector reports that it cannot decide (`Detector::undecided`, the core's alarm): 20 ms, past
/// the ~10 ms in which residual 5 names a free drum once it is the only candidate.
pub(crate) const UNDECIDED_ALARM_CYCLES: u32 = 20;

/// Residual 5 of rigid bodies: the plant's axial stiffness of a cable lies in
/// `[EA_SCALE_MIN, EA_SCALE_MAX]` times the robot file's (the randomized campaign's default
/// mismatch range, `cdpr_drive_sim::MismatchRanges::ea_scale`; Dyneema's effective rope
/// modulus varies about that much with load history and braid), so its true stretch rate is
/// `L tau_dot / (s EA)` for some `s` in that range: between `1 / EA_SCALE_MAX` and
/// `1 / EA_SCALE_MIN` of the nominal one.
pub(crate) const EA_SCALE_MIN: f64 = 0.5;

/// See [`EA_SCALE_MIN`].
pub(crate) const EA_SCALE_MAX: f64 = 2.0;

/// Residual 5 of rigid bodies: a single-fault hypothesis "cable `j` alone" must explain at
/// least this fraction of the parity vector's energy (`e_j^2 / (P_jj |e|^2)`, the squared
/// cosine between the parity vector `e = P L_dot` and cable `j`'s fault direction `P e_j`).
/// 8 cables on 6 DOF leave a 2-D parity space, in which the fault directions of several
/// cables of a symmetric frame are nearly collinear: those it cannot tell apart (the winch
/// band decides), the others it rules out. 0.5: the hypothesis explains more than the rest.
pub(crate) const RIGID_EXPLAINED_MIN: f64 = 0.5;

/// Ring slots (a power of two above [`MAX_WINDOW`], indexed with a mask).
const RING: usize = 32;
const RING_MASK: usize = RING - 1;

/// Running sums are rebased when their interval sum exceeds this, s.
const REBASE_S: f64 = 100.0;

/// Ring buffer of one cable's winch signals over the last [`MAX_WINDOW`] samples, as running
/// sums (so each window's sums are one difference, O(1) per window), and the nominal
/// statistics of its windowed tension estimates.
#[derive(Debug, Clone, Copy)]
struct WinchWindow {
    /// Running sum of motor torque times interval since the windows last restarted, N m s.
    cum_torque_dt: [f64; RING],
    /// Running sum of the trapezoidal pulley-rate integral, rad.
    cum_rate_dt: [f64; RING],
    /// Running sum of the intervals, s.
    cum_dt: [f64; RING],
    /// Pulley rate of the sample in each slot, rad/s.
    rate: [f64; RING],
    /// Slot of the newest sample.
    head: usize,
    /// Consecutive valid intervals ending at the newest sample (<= MAX_WINDOW).
    fill: usize,
    /// Running mean of each window's estimate, N.
    mean_n: [f64; WINDOWS.len()],
    /// Running mean absolute deviation of each window's estimate, N.
    dev_n: [f64; WINDOWS.len()],
    /// Statistics updates so far (saturating).
    count: [u32; WINDOWS.len()],
}

impl Default for WinchWindow {
    fn default() -> Self {
        Self {
            cum_torque_dt: [0.0; RING],
            cum_rate_dt: [0.0; RING],
            cum_dt: [0.0; RING],
            rate: [0.0; RING],
            head: 0,
            fill: 0,
            mean_n: [0.0; WINDOWS.len()],
            dev_n: [0.0; WINDOWS.len()],
            count: [0; WINDOWS.len()],
        }
    }
}

impl WinchWindow {
    /// Appends a sample; `interval_s` is `None` when the interval from the previous sample is
    /// not trusted (the windows restart at this sample, the running sums from 0).
    fn push(&mut self, torque_nm: f64, rate_rad_s: f64, interval_s: Option<f64>) {
        let prev = self.head;
        let h = (prev + 1) & RING_MASK;
        self.head = h;
        self.rate[h] = rate_rad_s;
        match interval_s {
            Some(dt) => {
                self.cum_torque_dt[h] = self.cum_torque_dt[prev] + torque_nm * dt;
                self.cum_rate_dt[h] =
                    self.cum_rate_dt[prev] + 0.5 * (rate_rad_s + self.rate[prev]) * dt;
                self.cum_dt[h] = self.cum_dt[prev] + dt;
                self.fill = (self.fill + 1).min(MAX_WINDOW);
                if self.cum_dt[h] > REBASE_S {
                    self.rebase();
                }
            }
            _ => {
                self.cum_torque_dt[h] = 0.0;
                self.cum_rate_dt[h] = 0.0;
                self.cum_dt[h] = 0.0;
                self.fill = 0;
            }
        }
    }

    /// Subtracts the running sums of the oldest slot a window can reach from every slot
    /// (keeps the sums small, so their differences keep full precision in long runs).
    fn rebase(&mut self) {
        let base = self.head.wrapping_sub(MAX_WINDOW) & RING_MASK;
        let (t0, w0, d0) = (
            self.cum_torque_dt[base],
            self.cum_rate_dt[base],
            self.cum_dt[base],
        );
        for k in 0..RING {
            self.cum_torque_dt[k] -= t0;
            self.cum_rate_dt[k] -= w0;
            self.cum_dt[k] -= d0;
        }
    }

    /// Durations of each window of [`WINDOWS`], s (0 where the buffer holds fewer valid
    /// intervals). Every cable sees the same intervals, so one cable's buffer gives them for
    /// all.
    fn durations(&self, out: &mut [f64; WINDOWS.len()]) {
        let h = self.head;
        for (o, m) in out.iter_mut().zip(WINDOWS) {
            let j = h.wrapping_sub(m) & RING_MASK;
            let d = self.cum_dt[h] - self.cum_dt[j];
            *o = if m <= self.fill && d > 0.0 { d } else { 0.0 };
        }
    }

    /// Mean winch-model tension over each window of [`WINDOWS`] (NaN where the buffer holds
    /// fewer valid intervals), N, by [`Winch::mean_tension_n`]; `dur_s` from
    /// [`WinchWindow::durations`].
    fn estimates(
        &self,
        winch: &Winch,
        dur_s: &[f64; WINDOWS.len()],
        out: &mut [f64; WINDOWS.len()],
    ) {
        let h = self.head;
        for ((o, m), dur) in out.iter_mut().zip(WINDOWS).zip(dur_s) {
            *o = if m <= self.fill && *dur > 0.0 {
                let j = h.wrapping_sub(m) & RING_MASK;
                let mean = winch.mean_tension_n(
                    self.cum_torque_dt[h] - self.cum_torque_dt[j],
                    self.rate[h] - self.rate[j],
                    self.cum_rate_dt[h] - self.cum_rate_dt[j],
                    *dur,
                );
                if mean.is_finite() { mean } else { f64::NAN }
            } else {
                f64::NAN
            };
        }
    }

    /// Offsets (lower, upper) of each window's true mean tension from its nominal estimate, N, for
    /// every winch of the declared uncertainty `unc` (`WinchUncertainty::tension_band_n`
    /// with the window's mean inertia term `I (beta_d,k - beta_d,k-m) / (r D)`, damping term
    /// `C (beta_k - beta_k-m) / (r D)` and mean drum rate); NaN where the window is not valid.
    fn upper_offsets(
        &self,
        winch: &Winch,
        unc: &crate::params::WinchUncertainty,
        tension_max_n: f64,
        dur_s: &[f64; WINDOWS.len()],
        out: &mut [(f64, f64); WINDOWS.len()],
    ) {
        let h = self.head;
        for ((o, m), dur) in out.iter_mut().zip(WINDOWS).zip(dur_s) {
            *o = if m <= self.fill && *dur > 0.0 {
                let j = h.wrapping_sub(m) & RING_MASK;
                let r = winch.drum_radius_m;
                let mean_rate = (self.cum_rate_dt[h] - self.cum_rate_dt[j]) / dur;
                let inertia = winch.inertia_kg_m2 * (self.rate[h] - self.rate[j]) / (r * dur);
                let viscous = winch.damping_nm_s_per_rad * mean_rate / r;
                unc.tension_band_n(
                    inertia,
                    viscous,
                    mean_rate,
                    COULOMB_DEADBAND_RAD_S,
                    tension_max_n,
                )
            } else {
                (f64::NAN, f64::NAN)
            };
        }
    }

    /// Updates the nominal statistics of each window with its estimate (NaN skipped).
    fn learn(&mut self, est: &[f64; WINDOWS.len()]) {
        for w in 0..WINDOWS.len() {
            let t = est[w];
            if !t.is_finite() {
                continue;
            }
            self.count[w] = self.count[w].saturating_add(1);
            // cumulative average first, then exponential (~50 ms mean, ~100 ms deviation)
            let (a_mean, a_dev) = if self.count[w] > 100 {
                (0.02, 0.01)
            } else {
                let inv = 1.0 / f64::from(self.count[w]);
                (inv.max(0.02), inv.max(0.01))
            };
            if self.count[w] == 1 {
                self.mean_n[w] = t;
                self.dev_n[w] = 0.0;
            } else {
                self.dev_n[w] += a_dev * ((t - self.mean_n[w]).abs() - self.dev_n[w]);
                self.mean_n[w] += a_mean * (t - self.mean_n[w]);
            }
        }
    }

    /// Forgets the samples and the statistics. Only the newest slot is cleared: the windows
    /// read the slots of the last `fill` intervals and the newest one (the base of the next
    /// interval), and a restart empties the former (`fill = 0`); the next push with an
    /// interval overwrites the slot after the newest. (Clearing every slot of every cable
    /// was a 13 kB memset per stale cycle.)
    fn reset(&mut self) {
        let h = self.head;
        self.cum_torque_dt[h] = 0.0;
        self.cum_rate_dt[h] = 0.0;
        self.cum_dt[h] = 0.0;
        self.rate[h] = 0.0;
        self.fill = 0;
        self.mean_n = [0.0; WINDOWS.len()];
        self.dev_n = [0.0; WINDOWS.len()];
        self.count = [0; WINDOWS.len()];
    }
}

/// Debounce of a second break when the winch reel-in deficit confirms it, cycles (instead of
/// `recovery_debounce_cycles`). A broken cable's estimate stays at ~0 against a commanded
/// tension of at least `tension_min_n`; ten consecutive votes (10 ms at 1 kHz) keep a single
/// noisy estimate from declaring a break.
pub const SETTLED_RECOVERY_DEBOUNCE_CYCLES: u32 = 10;

/// Debounce of a second break of a rigid-body robot's elastic cable, cycles (with the reel-in
/// confirmation of `DetectInput::reel_in_allowance_m`): while the remaining cables brake a
/// 6-DOF platform at their bounds, an intact cable commanded at its lower bound goes slack for
/// tens to hundreds of milliseconds (the drum follows the braking reference, the platform
/// does not quite), and a slack cable's winch signature is that of a broken one until it is
/// taut again. With the winch damping referenced to the platform's achievable motion
/// (`crate::core::TWIST_FILTER_TIME_S`) the episodes are left only where physics forces them:
/// a cut far outside the 7-cable static workspace drops the platform faster than a drum
/// driven at its lower-bound tension reels in (10 N gives 3.2 m/s^2 of cable on `ipanema_2`),
/// and several lower cables are slack together for 100 to 150 ms; while several are slack the
/// reel-in deficit (measured against the fit of the other, partly slack, cables) is no longer
/// a reliable witness (lockstep grid with the recovery debounce of 100 cycles: ten false
/// second breaks 128 to 142 cycles after the first). Half a second of votes at ~0 N against
/// a commanded tension of at least its lower bound names a broken cable. The same debounce
/// applies to a vote without the reel-in witness (the fit of the other cables fails, as after
/// a real second cut, when the cut cable is among them): there a slack intact cable and the
/// cut one vote alike, and the one that started first is the cut one.
pub const RIGID_SECOND_BREAK_DEBOUNCE_CYCLES: u32 = 500;

/// Growth of the reel-in deficit (length the other cables' geometry gives a cable minus its
/// measured length) since the cable started voting that confirms a second break against a
/// commanded tension, m. A free drum spun up by the motor torque winds in cable
/// quadratically in time (2 mm after about 10 ms on `planar_square_4`); an intact cable that
/// goes slack pays out instead (the deficit falls). Encoder and FK noise are ~1e-5 m.
pub(crate) const REEL_IN_GROWTH_M: f64 = 0.002;

/// Length that the geometry of the other trusted cables gives cable `i`, minus its measured
/// length, m (`None` when the others do not fix the position, or their fit fails).
fn reel_in_deficit_m(
    kernel: &mut Kernel,
    cfg: &SupervisorConfig,
    d: &DetectInput<'_>,
    active: CableMask,
    i: usize,
) -> Option<f64> {
    let others = active & !(1u16 << i);
    if !in_mask(active, i) || (others.count_ones() as usize) < kernel.dof() {
        return None;
    }
    let (rms, predicted_m, ok) = kernel.check_fit(d.lengths_m, others, d.pose, i);
    if !ok || rms > 0.25 * cfg.loo_residual_m {
        return None;
    }
    Some(predicted_m - d.lengths_m[i])
}

/// Parity projector `P = I - S^T (S S^T)^-1 S` of the active cables' structure matrix `S`
/// (dof x n, the kernel's estimate kinematics) into `p` (active rows and columns; the others
/// are left as they are). `false` when `S S^T` is singular. Allocation-free (fixed-size
/// Cholesky of at most 6 x 6).
fn parity_projector(
    kernel: &Kernel,
    active: CableMask,
    n: usize,
    dof: usize,
    p: &mut [[f64; MAX_CABLES]; MAX_CABLES],
) -> bool {
    use nalgebra::{SMatrix, SVector};
    let mut g = SMatrix::<f64, MAX_DOF, MAX_DOF>::identity();
    for a in 0..dof {
        for b in 0..dof {
            g[(a, b)] = 0.0;
        }
    }
    for k in (0..n).filter(|k| in_mask(active, *k)) {
        let c = kernel.kin.structure_column(k);
        for a in 0..dof {
            for b in 0..dof {
                g[(a, b)] += c[a] * c[b];
            }
        }
    }
    let Some(chol) = g.cholesky() else {
        return false;
    };
    // x_k = (S S^T)^-1 s_k
    let mut x = [[0.0; MAX_DOF]; MAX_CABLES];
    for k in (0..n).filter(|k| in_mask(active, *k)) {
        let c = kernel.kin.structure_column(k);
        let mut v = SVector::<f64, MAX_DOF>::zeros();
        for a in 0..dof {
            v[a] = c[a];
        }
        let sol = chol.solve(&v);
        for a in 0..dof {
            x[k][a] = sol[a];
        }
    }
    for j in (0..n).filter(|j| in_mask(active, *j)) {
        let cj = kernel.kin.structure_column(j);
        for k in (0..n).filter(|k| in_mask(active, *k)) {
            p[j][k] = f64::from(u8::from(j == k)) - (0..dof).map(|a| cj[a] * x[k][a]).sum::<f64>();
        }
    }
    true
}

/// Rigid bodies: the leave-one-out fit residuals (residual 3) linearized at the pose
/// estimate, m: with `r = L - L(x)` the measured minus the estimate's lengths and `e = P r`
/// (`P` of [`parity_projector`] over `active`), the least-squares fit without cable `k` leaves
/// the residual sum of squares `|e|^2 - e_k^2 / P_kk` (the rank-one downdate of the
/// fit), so its RMS over the other active cables is `sqrt((|e|^2 - e_k^2 / P_kk) / (m - 1))`.
/// It differs from the refitted (Levenberg-Marquardt) one by the second-order term of the
/// length function, about `dx^2 / L` for the pose offset `dx` of the fit without `k` (3e-5 m
/// at 1 cm on 3-m cables, 0.3 mm at 3 cm; unit test: within 0.1 mm + 10 %, against the 5 mm
/// threshold of residual 3; the full fit's 2 cm stays refitted), and costs one 8 x 8 product instead
/// of 8 iterative fits (about half of the nominal cycle of `ipanema_2`).
fn linearized_leave_one_out(
    kernel: &Kernel,
    p: &[[f64; MAX_CABLES]; MAX_CABLES],
    active: CableMask,
    n: usize,
    lengths_m: &[f64; MAX_CABLES],
    fit_rms_m: &mut [f64; MAX_CABLES],
) {
    *fit_rms_m = [f64::NAN; MAX_CABLES];
    let model = kernel.kin.lengths_m();
    let m_active = active.count_ones() as usize;
    if m_active < 2 {
        return;
    }
    let mut e = [0.0; MAX_CABLES];
    let mut e2 = 0.0;
    for j in (0..n).filter(|j| in_mask(active, *j)) {
        e[j] = (0..n)
            .filter(|k| in_mask(active, *k))
            .map(|k| p[j][k] * (lengths_m[k] - model[k]))
            .sum::<f64>();
        e2 += e[j] * e[j];
    }
    for k in (0..n).filter(|k| in_mask(active, *k)) {
        if p[k][k] > 1e-6 {
            let ss = (e2 - e[k] * e[k] / p[k][k]).max(0.0);
            fit_rms_m[k] = (ss / (m_active - 1) as f64).sqrt();
        }
    }
}

/// Residual 5 of rigid bodies, per cycle (allocation-free), from the parity projector `P`
/// of [`parity_projector`]: per active cable `j`,
/// - the deleted length-rate residual of the stretch-corrected rates
///   `f_j = (P (L_u_dot + c s))_j / P_jj`, m/s (`L_u_dot` the unwound rates `-r beta_dot`,
///   `s` the nominal stretch rates `L tau_dot / EA` from `DetectInput::compliance_m_per_n`, `c`
///   the midpoint of the stretch-rate factor `1 / EA scale` over `[EA_SCALE_MIN,
///   EA_SCALE_MAX]`): the reel-in of cable `j` beyond what the other cables' geometry
///   allows, if `j` alone is faulty (the residual of the twist fitted to the others), and
/// - its stretch band `b_j = h sum_k |P_jk| |s_k| / P_jj`, m/s, `h` the half-width of that
///   factor: the largest part of `f_j` the EA uncertainty can make with every cable intact
///   (`f_j` is linear in the stretch rates; each enters with `|P_jk| / P_jj`).
///
/// `fraction[j] = e_j^2 / (P_jj |e|^2)` (see [`RIGID_EXPLAINED_MIN`]).
#[allow(clippy::too_many_arguments)]
fn rigid_parity(
    p: &[[f64; MAX_CABLES]; MAX_CABLES],
    active: CableMask,
    n: usize,
    unwound_rate_m_s: &[f64; MAX_CABLES],
    stretch_rate_m_s: &[f64; MAX_CABLES],
    residual_m_s: &mut [f64; MAX_CABLES],
    band_m_s: &mut [f64; MAX_CABLES],
    fraction: &mut [f64; MAX_CABLES],
) {
    let inv_lo = 1.0 / EA_SCALE_MAX;
    let inv_hi = 1.0 / EA_SCALE_MIN;
    let mid = 0.5 * (inv_lo + inv_hi);
    let half = 0.5 * (inv_hi - inv_lo);
    let mut e = [0.0; MAX_CABLES];
    let mut pjj = [0.0; MAX_CABLES];
    let mut e2 = 0.0;
    for j in (0..n).filter(|j| in_mask(active, *j)) {
        let (mut ej, mut bj) = (0.0, 0.0);
        pjj[j] = p[j][j];
        for k in (0..n).filter(|k| in_mask(active, *k)) {
            let pjk = p[j][k];
            ej += pjk * (unwound_rate_m_s[k] + mid * stretch_rate_m_s[k]);
            bj += pjk.abs() * stretch_rate_m_s[k].abs();
        }
        e[j] = ej;
        e2 += ej * ej;
        band_m_s[j] = half * bj;
    }
    for j in (0..n).filter(|j| in_mask(active, *j)) {
        // a cable whose fault the others' geometry cannot see (P_jj ~ 0) has no residual
        if pjj[j] > 1e-6 {
            residual_m_s[j] = e[j] / pjj[j];
            band_m_s[j] /= pjj[j];
            fraction[j] = if e2 > 0.0 {
                e[j] * e[j] / (pjj[j] * e2)
            } else {
                0.0
            };
        } else {
            residual_m_s[j] = f64::NAN;
            band_m_s[j] = f64::NAN;
            fraction[j] = 0.0;
        }
    }
}

/// Detector state (debounce counters, previous rates).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Detector {
    prev_rate_rad_s: [f64; MAX_CABLES],
    prev_t_ns: u64,
    prev_seq: u64,
    has_prev: bool,
    votes: [u32; MAX_CABLES],
    deficit_start_m: [f64; MAX_CABLES],
    /// Per cable: the reel-in deficit of the last recovery cycle it did not vote in (taut), m
    /// (NaN before one).
    taut_deficit_m: [f64; MAX_CABLES],
    ref_n: [f64; MAX_CABLES],
    dev_n: [f64; MAX_CABLES],
    has_ref: bool,
    windows: [WinchWindow; MAX_CABLES],
    /// Per cable: running mean absolute length-rate residual in nominal flight, m/s.
    geo_dev_m_s: [f64; MAX_CABLES],
    /// Per cable: running mean of the length-rate residual in nominal flight, m/s.
    geo_mean_m_s: [f64; MAX_CABLES],
    /// Updates of `geo_dev_m_s` so far (saturating).
    geo_count: u32,
    /// Consecutive nominal-flight cycles with inconsistent length rates and no cable named.
    undecided_cycles: u32,
    /// Consecutive cycles with inconsistent length rates.
    geo_run: u32,
}

impl Default for Detector {
    fn default() -> Self {
        Self {
            prev_rate_rad_s: [0.0; MAX_CABLES],
            prev_t_ns: 0,
            prev_seq: 0,
            has_prev: false,
            votes: [0; MAX_CABLES],
            deficit_start_m: [f64::NAN; MAX_CABLES],
            taut_deficit_m: [f64::NAN; MAX_CABLES],
            ref_n: [0.0; MAX_CABLES],
            dev_n: [0.0; MAX_CABLES],
            has_ref: false,
            windows: [WinchWindow::default(); MAX_CABLES],
            geo_dev_m_s: [0.0; MAX_CABLES],
            geo_mean_m_s: [0.0; MAX_CABLES],
            geo_count: 0,
            undecided_cycles: 0,
            geo_run: 0,
        }
    }
}

/// Inputs of one detection step (already validated and estimated).
pub(crate) struct DetectInput<'a> {
    /// The accepted sample.
    pub sample: &'a Sample,
    /// Measured lengths, m.
    pub lengths_m: &'a [f64; MAX_CABLES],
    /// Measured length rates, m/s.
    pub length_rate_m_s: &'a [f64; MAX_CABLES],
    /// Rigid bodies: each cable's axial compliance `L / EA` at its unwound length and the
    /// robot file's EA, m/N; `None` for point masses (inextensible in the guard's model).
    /// Residual 5 of rigid bodies corrects the length rates by the stretch rates
    /// `L tau_dot / EA` and tolerates their EA uncertainty ([`rigid_parity`]).
    pub compliance_m_per_n: Option<&'a [f64; MAX_CABLES]>,
    /// Current pose estimate (first dof entries; the kernel's estimate kinematics is at it).
    pub pose: &'a [f64; MAX_DOF],
    /// Cables already known broken (excluded from voting).
    pub broken: CableMask,
    /// Tensions the drive was commanded to apply (recovery / hold), used as the expected
    /// level instead of the nominal-flight average.
    pub expected_n: Option<&'a [f64; MAX_CABLES]>,
    /// Debounce to use this cycle (longer during a recovery: transient slack while the drive
    /// switches to the commanded torques is not a second break; shortened to
    /// [`SETTLED_RECOVERY_DEBOUNCE_CYCLES`] when the reel-in deficit confirms the break).
    pub debounce_cycles: u32,
    /// Per cable: how far (m) the reel-in deficit of a voting cable must exceed its value when
    /// the cable was last taut (its last non-voting recovery cycle) to confirm a second break,
    /// on top of the growth [`REEL_IN_GROWTH_M`] (rigid bodies: twice the stretch at the upper
    /// tension bound, `2 tension_max_n L / EA`). A slack intact cable's deficit grows too
    /// while the motion or its drum takes up the slack, but it is taut again (and stops voting)
    /// before its deficit passes the taut value; the deficit is measured against the pose
    /// fitted to the other cables' unstretched lengths, so the taut value drifts with their
    /// stretch, by up to about their stretch range. A broken cable's drum winds in without
    /// bound. 0 where the growth alone confirms (point masses).
    pub reel_in_allowance_m: &'a [f64; MAX_CABLES],
}

impl Detector {
    /// Forgets the rate history (new session, after a gap of stale cycles).
    pub(crate) fn reset_history(&mut self) {
        self.has_prev = false;
        self.has_ref = false;
        self.votes = [0; MAX_CABLES];
        self.geo_count = 0;
        self.undecided_cycles = 0;
        self.geo_run = 0;
        self.geo_dev_m_s = [0.0; MAX_CABLES];
        self.geo_mean_m_s = [0.0; MAX_CABLES];
        for w in &mut self.windows {
            w.reset();
        }
    }

    /// `true` while the length rates have been inconsistent for [`UNDECIDED_ALARM_CYCLES`]
    /// nominal-flight cycles without a cable to name (several or no candidates): the
    /// detector sees a fault it cannot isolate, and says so (the core raises its alarm).
    pub(crate) fn undecided(&self) -> bool {
        self.undecided_cycles >= UNDECIDED_ALARM_CYCLES
    }

    /// Residual 4: some window's mean tension is below the slack threshold of its level
    /// ([`WINDOW_SLACK_FRACTION`] of its running mean, at most half of `tension_min_n`, at
    /// least `slack_floor_n`) and more than [`WINDOW_SIGMA_FACTOR`] of its own mean absolute
    /// deviations below that level, after [`WINDOW_WARMUP`] samples of statistics.
    fn window_vote(
        &self,
        c: &crate::params::CableParams,
        cfg: &SupervisorConfig,
        i: usize,
        est: &[f64; WINDOWS.len()],
        band: &[(f64, f64); WINDOWS.len()],
    ) -> bool {
        let w = &self.windows[i];
        (0..WINDOWS.len()).any(|k| {
            let t = est[k];
            // the largest true mean tension the declared winch uncertainty allows
            let t_hi = t + band[k].1;
            let level = w.mean_n[k];
            if !(t.is_finite() && w.count[k] >= WINDOW_WARMUP) {
                return false;
            }
            let mut thr = WINDOW_SLACK_FRACTION * level.max(c.tension_min_n);
            if c.tension_min_n > 0.0 {
                thr = thr.min(0.5 * c.tension_min_n);
            }
            let thr = thr.max(cfg.slack_floor_n);
            t_hi < thr && level - t > WINDOW_SIGMA_FACTOR * w.dev_n[k]
        })
    }

    /// Runs one detection step, fills `res` and returns the cable declared broken this cycle.
    pub fn step(
        &mut self,
        kernel: &mut Kernel,
        robot: &RobotParams,
        cfg: &SupervisorConfig,
        d: &DetectInput<'_>,
        res: &mut Residuals,
    ) -> Option<usize> {
        let n = robot.n_cables;
        res.n_cables = n;
        let s = d.sample;
        // Finite-difference drum acceleration between this sample and the previous accepted
        // one. The interval is the drive's own: the sequence-number difference times the
        // period when a few samples were lost in transport (a gap of up to MAX_ACCEL_GAP
        // periods: the mean acceleration over it is still the winch model's, and a break
        // inside the gap is seen on the next sample), else the timestamps; trusted only when
        // about one to MAX_ACCEL_GAP periods (no scheduling hiccup of the drive host).
        let period = cfg.cycle_ns as f64 * 1e-9;
        let dt = if self.has_prev {
            sample_interval_s(self.prev_seq, self.prev_t_ns, s.seq, s.t_mono_ns, period)
        } else {
            (s.t_mono_ns.saturating_sub(self.prev_t_ns)) as f64 * 1e-9
        };
        let accel_ok =
            self.has_prev && dt > 0.5 * period && dt < (MAX_ACCEL_GAP as f64 + 0.5) * period;
        let interval = accel_ok.then_some(dt);
        let mut win_est = [[f64::NAN; WINDOWS.len()]; MAX_CABLES];
        for i in 0..n {
            self.windows[i].push(s.torque_nm[i], s.rate_rad_s[i], interval);
        }
        let mut dur = [0.0; WINDOWS.len()];
        self.windows[0].durations(&mut dur);
        let mut win_band = [[(f64::NAN, f64::NAN); WINDOWS.len()]; MAX_CABLES];
        for i in 0..n {
            self.windows[i].estimates(&kernel.winches[i], &dur, &mut win_est[i]);
            self.windows[i].upper_offsets(
                &kernel.winches[i],
                &cfg.winch_uncertainty,
                robot.cables[i].tension_max_n,
                &dur,
                &mut win_band[i],
            );
        }
        let all = full_mask(n);
        let active = all & !d.broken;
        // full fit over the still-trusted cables
        let (full_rms_m, _, _) = kernel.check_fit(d.lengths_m, active, d.pose, 0);
        let dof = kernel.dof();
        let redundancy = (active.count_ones() as usize).saturating_sub(dof);
        let mut loo_fit_m = [f64::NAN; MAX_CABLES];
        // rigid bodies: the parity projector of the active cables at the estimate (residuals
        // 3 linearized and 5)
        let mut proj = [[0.0; MAX_CABLES]; MAX_CABLES];
        let proj_ok =
            robot.motion.is_rigid() && parity_projector(kernel, active, n, dof, &mut proj);
        if redundancy >= 2 && proj_ok {
            linearized_leave_one_out(kernel, &proj, active, n, d.lengths_m, &mut loo_fit_m);
        } else if redundancy >= 2 {
            kernel.leave_one_out(d.lengths_m, active, d.pose, &mut loo_fit_m);
        }
        let mut best_loo = (usize::MAX, f64::INFINITY, 0usize);
        // per cable: the largest true tension the declared winch uncertainty allows, N
        let mut tau_hi = [f64::NAN; MAX_CABLES];
        for i in 0..n {
            let beta_dd = if accel_ok {
                (s.rate_rad_s[i] - self.prev_rate_rad_s[i]) / dt
            } else {
                0.0
            };
            let w = &kernel.winches[i];
            let tau_hat = w.tension_n(s.torque_nm[i], s.rate_rad_s[i], beta_dd);
            res.tension_est_n[i] = tau_hat;
            tau_hi[i] = tau_hat
                + cfg
                    .winch_uncertainty
                    .tension_band_n(
                        w.inertia_kg_m2 * beta_dd / w.drum_radius_m,
                        w.damping_nm_s_per_rad * s.rate_rad_s[i] / w.drum_radius_m,
                        s.rate_rad_s[i],
                        COULOMB_DEADBAND_RAD_S,
                        robot.cables[i].tension_max_n,
                    )
                    .1;
            let mask_wo = active & !(1u16 << i);
            let mut xi = [0.0; MAX_DOF];
            let spans = in_mask(active, i)
                && matches!(
                    twist_from_length_rates(
                        &kernel.kin,
                        &d.length_rate_m_s[..n],
                        mask_wo,
                        &mut xi[..dof]
                    ),
                    Ok(true)
                );
            res.rate_residual_m_s[i] = if spans {
                let col = kernel.kin.structure_column(i);
                d.length_rate_m_s[i] + (0..dof).map(|k| col[k] * xi[k]).sum::<f64>()
            } else {
                f64::NAN
            };
            res.loo_residual_m[i] = if redundancy >= 2 && in_mask(active, i) {
                let r = loo_fit_m[i];
                if r < best_loo.1 {
                    best_loo = (i, r, best_loo.2);
                }
                if r < cfg.loo_residual_m * 0.25 {
                    best_loo.2 += 1;
                }
                r
            } else {
                f64::NAN
            };
        }
        // Residual 5 (nominal flight): the length rates are inconsistent (some cable's rate
        // residual against the twist of the others is outside GEO_SIGMA_FACTOR of its own
        // nominal deviation and above GEO_FLOOR_M_S) and exactly one trusted cable's winch
        // band admits a slack cable (some window's lower bound under the declared
        // uncertainty is below its slack threshold): a free drum spun up by the drive's
        // torque reels in faster than the platform moves, and the winch model with a larger
        // plant inertia reads most of that torque as tension (its upper bound stays high),
        // but not its lower bound. Several candidates: no vote (cannot tell which).
        // Rigid bodies (elastic cables): the residuals of the stretch-corrected rates, each
        // with the band the EA uncertainty allows on top of its nominal noise
        // ([`rigid_parity`]); the residuals of the module's rates above are replaced.
        let mut stretch_band = [0.0; MAX_CABLES];
        let mut explained = [1.0; MAX_CABLES];
        let rigid_rates = match d.compliance_m_per_n {
            Some(cm) if proj_ok => {
                // tension rate per cable: the mean over the last 8 samples against the mean
                // over the last 16 (centres 8 samples apart), N/s; its encoder-rate noise is
                // about `sqrt(2) sigma_rate I / (r 8 dt) / (4 dt)` (75 N/s at 0.01 rad/s on
                // ipanema_2, 5 mm/s of stretch rate), the one-sample estimate's differences
                // are 30 times noisier. It lags by about 8 ms: the nominal flight's tension
                // rates change slowly, and the cut cable's reel-in grows faster
                let mut sr = [0.0; MAX_CABLES];
                for i in 0..n {
                    let (m8, m16) = (win_est[i][1], win_est[i][2]);
                    let rate = (m8 - m16) / (0.25 * dur[2]);
                    sr[i] = if rate.is_finite() { cm[i] * rate } else { 0.0 };
                }
                let mut r = [f64::NAN; MAX_CABLES];
                rigid_parity(
                    &proj,
                    active,
                    n,
                    d.length_rate_m_s,
                    &sr,
                    &mut r,
                    &mut stretch_band,
                    &mut explained,
                );
                res.rate_residual_m_s[..n].copy_from_slice(&r[..n]);
                true
            }
            _ => false,
        };
        let mut geo_sig = 0.0_f64;
        let mut geo_dev = [0.0; MAX_CABLES];
        let mut geo_z = [0.0; MAX_CABLES];
        for i in 0..n {
            let r = res.rate_residual_m_s[i];
            if in_mask(active, i) && r.is_finite() && self.geo_count >= WINDOW_WARMUP {
                geo_dev[i] = r - self.geo_mean_m_s[i];
                let z = geo_dev[i].abs()
                    / ((self.geo_dev_m_s[i] * GEO_SIGMA_FACTOR).max(GEO_FLOOR_M_S)
                        + stretch_band[i]);
                geo_z[i] = z;
                geo_sig = geo_sig.max(z);
            }
        }
        let geo_inconsistent = geo_sig > 1.0;
        // candidates: the cable reels in faster than the others' geometry allows (a free drum
        // spun up by the drive's torque; an intact cable's drum follows the platform) and its
        // winch band admits a slack cable; ranked by the drop of its windowed estimates below
        // their levels, in their own deviations (a cut is a step, a load change is not)
        let mut best = (usize::MAX, 0.0_f64);
        let mut second = 0.0_f64;
        let mut n_candidates = 0;
        // point masses: the best candidate was loaded, and a slack intact cable competes
        // for the explanation (see below)
        let mut best_loaded = false;
        let point_mass = !robot.motion.is_rigid();
        // Rigid bodies: the stretch rates of their elastic cables under fast tension changes
        // (L / EA dT/dt, a few cm/s on ipanema_8) make the unwound-length rates inconsistent
        // with no cable cut (residual 5 on the unwound rates named healthy cables in nominal
        // flight on ipanema_2 and ipanema_8): the rates are corrected by the nominal stretch
        // rates and each residual tolerates the band of the EA uncertainty (`rigid_parity`);
        // a candidate must also explain the parity vector ([`RIGID_EXPLAINED_MIN`]).
        let geo_applies = d.expected_n.is_none() && (!robot.motion.is_rigid() || rigid_rates);
        if geo_inconsistent && geo_applies {
            for i in 0..n {
                // point masses: a cable that does not reel in is looked at too (it may be a
                // slack intact cable, below)
                if !in_mask(active, i) || (geo_dev[i] >= 0.0 && !point_mass) {
                    continue;
                }
                // rigid: the hypothesis "cable i alone" explains the parity vector, and its
                // own residual is outside its noise and stretch band
                if rigid_rates && (explained[i] < RIGID_EXPLAINED_MIN || geo_z[i] <= 1.0) {
                    continue;
                }
                let c = &robot.cables[i];
                let thr = (0.5 * c.tension_min_n).max(cfg.slack_floor_n);
                let w = &self.windows[i];
                let mut admits_slack = false;
                let mut loaded = false;
                // some window's level is below twice the threshold by more than
                // WINDOW_SIGMA_FACTOR of its deviations: slack in nominal flight, not only
                // a level read low by the winch-model bias (stadium_camera, tension_min 0:
                // an intact taut cable's level can read -50 N with deviations of 20 N)
                let mut slack_level = false;
                let mut score = 0.0_f64;
                for k in 0..WINDOWS.len() {
                    let lo = win_est[i][k] + win_band[i][k].0;
                    if !(lo.is_finite() && w.count[k] >= WINDOW_WARMUP) {
                        continue;
                    }
                    admits_slack |= lo < thr;
                    loaded |= w.mean_n[k] > 2.0 * thr;
                    slack_level |= w.mean_n[k] + WINDOW_SIGMA_FACTOR * w.dev_n[k] < 2.0 * thr;
                    score = score.max((w.mean_n[k] - win_est[i][k]) / w.dev_n[k].max(1e-9));
                }
                // a lightly loaded cable (level under twice its threshold: a healthy one
                // unloading towards its lower bound has inconsistent rates too) is a candidate
                // only when its estimate stepped down ([`GEO_UNLOADED_DROP_SCORE`] deviations:
                // prototype_2dof_200n's cable 0, cut near its 1 N bound, on the nominal plant)
                let reels_in = geo_dev[i] < 0.0;
                if point_mass && !loaded && slack_level && !reels_in {
                    // Point masses: a cable that was slack in nominal flight (level under
                    // twice its threshold) and does not reel in: a slack intact cable, whose
                    // unwound length is not its geometric length, makes the rates
                    // inconsistent on its own (and again when it is taken up), and with
                    // n = dof + 1 cables the one parity relation spreads that residual over
                    // every cable, so a loaded cable whose tension really changes with the
                    // load redistribution looks like a candidate (the default-config false
                    // break of prototype_2dof cable 2 at seq 5203 in
                    // tests/lockstep_false_alarm.rs: cable 0 re-tensioned from 0 N, cable 2
                    // unloaded from 2.0 to 1.1 N). The geometry cannot tell them apart: the
                    // slack cable counts as a candidate with a drop score of 0 (it did not
                    // drop), so the other is named only by the rank rule (a drop of
                    // GEO_RANK_MIN_SCORE deviations, a cut's step), else undecided. (Blocking
                    // outright left prototype_2dof_200n cuts, with cable 0 on its 1 N bound at
                    // home, undecided or named late: 38 against 41 of 52 right, seed 14.)
                    n_candidates += 1;
                } else if admits_slack
                    && reels_in
                    && (loaded || point_mass || score > GEO_UNLOADED_DROP_SCORE)
                {
                    // (point masses: a lightly loaded candidate that reels in is ranked with
                    // the others, named only by its drop score, below)
                    n_candidates += 1;
                    if score > best.1 {
                        second = best.1;
                        best = (i, score);
                        best_loaded = loaded;
                    } else {
                        second = second.max(score);
                    }
                }
            }
        }
        self.geo_run = if geo_inconsistent {
            self.geo_run.saturating_add(1)
        } else {
            0
        };
        // a cut is a step of the cable's estimate and a persistent ramp of the rates; a noise
        // excursion of the rates alone (a nominal plant's encoder noise) is neither
        // Point masses: once the detector has reported that it cannot decide
        // (UNDECIDED_ALARM_CYCLES of inconsistency), residual 5 names no cable until the rates
        // are consistent again: its levels are frozen while the load redistributes, so a
        // later drop score measures the redistribution, not a cut (a free drum is named
        // within ~10 cycles or not at all)
        let persistent = self.geo_run >= GEO_PERSIST_CYCLES
            && !(point_mass && self.undecided_cycles >= UNDECIDED_ALARM_CYCLES);
        let geo_vote = match n_candidates {
            1 if persistent
                && best.1 > GEO_MIN_DROP_SCORE
                && (best_loaded || !point_mass || best.1 > GEO_UNLOADED_DROP_SCORE) =>
            {
                Some(best.0)
            }
            2.. if persistent
                && best.1 > GEO_RANK_MIN_SCORE
                && best.1 > GEO_RANK_RATIO * second =>
            {
                Some(best.0)
            }
            _ => None,
        };
        // statistics are frozen while the rates are inconsistent, for at most
        // GEO_FREEZE_MAX_CYCLES: a longer inconsistency is a bias of the plant (learned), not
        // a cut (named by then, or reported undecided)
        let frozen = geo_inconsistent && self.geo_run <= GEO_FREEZE_MAX_CYCLES;
        // the rates stay inconsistent and no cable can be named: say so (alarm)
        self.undecided_cycles = if geo_inconsistent && geo_applies && geo_vote.is_none() {
            self.undecided_cycles.saturating_add(1)
        } else {
            0
        };
        // nominal mean and deviation of the rate residuals (not while they are inconsistent)
        if !frozen && accel_ok {
            self.geo_count = self.geo_count.saturating_add(1);
            let (a_mean, a_dev) = if self.geo_count > 100 {
                (GEO_MEAN_WEIGHT, GEO_DEV_WEIGHT)
            } else {
                let inv = 1.0 / f64::from(self.geo_count);
                (inv.max(GEO_MEAN_WEIGHT), inv.max(GEO_DEV_WEIGHT))
            };
            for i in 0..n {
                let r = res.rate_residual_m_s[i];
                if r.is_finite() {
                    if self.geo_count == 1 {
                        self.geo_mean_m_s[i] = r;
                        self.geo_dev_m_s[i] = 0.0;
                    } else {
                        self.geo_dev_m_s[i] +=
                            a_dev * ((r - self.geo_mean_m_s[i]).abs() - self.geo_dev_m_s[i]);
                        self.geo_mean_m_s[i] += a_mean * (r - self.geo_mean_m_s[i]);
                    }
                }
            }
        }
        // unique consistent exclusion while the full fit is inconsistent
        let loo_vote = if redundancy >= 2 && full_rms_m > cfg.loo_residual_m && best_loo.2 == 1 {
            Some(best_loo.0)
        } else {
            None
        };
        // (cable, consecutive votes, tension drop below its level in N)
        let mut declared: Option<(usize, u32, f64)> = None;
        for i in 0..n {
            if !in_mask(active, i) {
                self.votes[i] = 0;
                continue;
            }
            let c = &robot.cables[i];
            let tau_hat = res.tension_est_n[i];
            // During a recovery / hold the guard itself commands the tensions. When the other
            // trusted cables fix the position on their own, the vote compares the estimate
            // with the commanded tension (known exactly; the running mean would follow a
            // broken cable's estimate down to ~0, and its deviation, inflated by the
            // switch-over transient, would mask the drop), and the declaration needs the winch
            // over-speed signature: while it votes, the drum reels in more cable than the
            // anchor-platform distance given by the other cables allows (the reel-in deficit
            // grows). A cable that merely goes slack gets longer than that distance instead.
            let commanded = d
                .expected_n
                .map(|e| e[i])
                .filter(|t| t.is_finite() && *t > 0.0);
            let deficit = match commanded {
                Some(_) => reel_in_deficit_m(kernel, cfg, d, active, i),
                None => None,
            };
            let level = match (commanded, deficit, d.expected_n) {
                (Some(t), Some(_), _) => t,
                (_, _, Some(e)) => e[i].min(self.ref_n[i]),
                _ => self.ref_n[i],
            };
            // below a fraction of the expected level, and below half the minimum tension when
            // the robot has one (a cable at its lower bound is not broken) ...
            let mut thr = cfg.slack_fraction * level.max(c.tension_min_n);
            if c.tension_min_n > 0.0 {
                thr = thr.min(0.5 * c.tension_min_n);
            }
            let thr = thr.max(cfg.slack_floor_n);
            // ... and a drop well outside the estimator's own noise (mean absolute deviation);
            // against a commanded level, outside `noise_factor * slack_floor_n`
            let clear_drop = match deficit {
                Some(_) => level - tau_hat > cfg.noise_factor * cfg.slack_floor_n,
                None => level - tau_hat > cfg.noise_factor * self.dev_n[i],
            };
            let measured = s.tension_n[i];
            // in nominal flight the estimate's upper bound under the declared winch
            // uncertainty must be slack (a plant winch that differs from the file within the
            // declared ranges cannot vote); against a commanded level the nominal estimate
            // (rigid bodies: the nominal estimate, their cuts are named by the slack vote
            // without residual 5)
            let tau_test = if d.expected_n.is_none() && !robot.motion.is_rigid() {
                tau_hi[i]
            } else {
                tau_hat
            };
            let slack = (accel_ok && self.has_ref && tau_test < thr && clear_drop)
                || (measured.is_finite() && measured < thr);
            // residual 4 (nominal flight only: during a recovery the guard commands the
            // tensions itself and the rules above apply)
            let windowed =
                d.expected_n.is_none() && self.window_vote(c, cfg, i, &win_est[i], &win_band[i]);
            let vote = slack || windowed || loo_vote == Some(i) || geo_vote == Some(i);
            self.votes[i] = if vote {
                self.votes[i].saturating_add(1)
            } else {
                0
            };
            if self.votes[i] == 1 {
                self.deficit_start_m[i] = deficit.unwrap_or(f64::NAN);
            }
            if let (0, Some(def)) = (self.votes[i], deficit) {
                self.taut_deficit_m[i] = def;
            }
            let (debounce, confirmed) = match deficit {
                Some(def) if d.reel_in_allowance_m[i] > 0.0 => (
                    RIGID_SECOND_BREAK_DEBOUNCE_CYCLES,
                    def - self.deficit_start_m[i] > REEL_IN_GROWTH_M
                        && def
                            > if self.taut_deficit_m[i].is_finite() {
                                self.taut_deficit_m[i]
                            } else {
                                self.deficit_start_m[i]
                            } + d.reel_in_allowance_m[i],
                ),
                Some(def) => (
                    d.debounce_cycles.min(SETTLED_RECOVERY_DEBOUNCE_CYCLES),
                    def - self.deficit_start_m[i] > REEL_IN_GROWTH_M,
                ),
                // elastic cables (rigid bodies) against a commanded tension without the reel-in
                // witness (the fit of the other cables fails, e.g. a second cut among them):
                // the tension vote alone does not tell a slack cable from a broken one, only
                // its persistence does
                None if commanded.is_some() && d.reel_in_allowance_m[i] > 0.0 => {
                    (RIGID_SECOND_BREAK_DEBOUNCE_CYCLES, true)
                }
                None => (d.debounce_cycles, true),
            };
            if self.votes[i] >= debounce.max(1) && confirmed {
                // Several cables can go slack together (the platform swings after the break
                // and a cable on the far side unloads; a transport gap can hide which went
                // first): name the one that started voting first, then the one that lost the
                // most tension (the broken cable carried its share of the load; a cable that
                // slackens by the motion was already lightly loaded). Comparing estimates
                // that are all ~0 would let the noise decide.
                let drop = level - tau_hat;
                let better = declared.is_none_or(|(_, v, best)| {
                    self.votes[i] > v || (self.votes[i] == v && drop > best)
                });
                if better {
                    declared = Some((i, self.votes[i], drop));
                }
            }
        }
        // nominal-flight tension level: slow average (about 50 ms) of the non-voting estimates
        if accel_ok {
            for i in 0..n {
                let t = res.tension_est_n[i];
                if !self.has_ref {
                    self.ref_n[i] = t;
                    self.dev_n[i] = 0.1 * t.abs();
                } else if self.votes[i] == 0 && !frozen && t.is_finite() {
                    self.dev_n[i] += 0.01 * ((t - self.ref_n[i]).abs() - self.dev_n[i]);
                    self.ref_n[i] += 0.02 * (t - self.ref_n[i]);
                }
            }
            self.has_ref = true;
        }
        for i in 0..n {
            if self.votes[i] == 0 && !frozen {
                self.windows[i].learn(&win_est[i]);
            }
        }
        res.votes = self.votes;
        self.prev_rate_rad_s = s.rate_rad_s;
        self.prev_t_ns = s.t_mono_ns;
        self.prev_seq = s.seq;
        self.has_prev = true;
        declared.map(|(i, _, _)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The linearized leave-one-out fits of rigid bodies against the refitted ones
    /// (Levenberg-Marquardt, `Kernel::leave_one_out`) on `ipanema_2`: lengths of a pose
    /// plus up to 6 mm of per-cable offsets (the unwound lengths miss the elastic stretch
    /// by about that much) and a 3 cm corruption of one cable, linearized at the 8-cable
    /// fit: every fit RMS within 0.1 mm + 10 % of the refitted one (the fits without a
    /// cable move the pose by up to a few cm here: second order `dx^2 / L`), and the fit without the
    /// corrupted cable is under residual 3's 5 mm (fits without a cable whose parity direction
    /// is collinear with the corrupted one's may be too: lengths cannot tell those apart).
    #[test]
    fn linearized_leave_one_out_matches_the_refitted_one() {
        #![allow(clippy::unwrap_used)]
        use cdpr_model::kinematics::Kinematics;
        let robot = cdpr_model::Robot::from_toml_path(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../configs/robots/ipanema_2.toml"
        ))
        .unwrap();
        let n = robot.n_cables();
        let mut kernel = Kernel::new(&robot).unwrap();
        let mut truth = Kinematics::new(&robot);
        let active = full_mask(n);
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut u = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..16 {
            let pose = [
                0.4 * (u() - 0.5),
                0.4 * (u() - 0.5),
                1.5 + 0.4 * (u() - 0.5),
                0.3 * (u() - 0.5),
                0.3 * (u() - 0.5),
                0.3 * (u() - 0.5),
            ];
            truth.update(&pose).unwrap();
            let mut lengths = [0.0; MAX_CABLES];
            for i in 0..n {
                lengths[i] = truth.lengths_m()[i] + 0.006 * u();
            }
            let bad = trial % n;
            lengths[bad] += 0.03;
            // the estimate: the 8-cable fit, the kernel's kinematics at it
            let fit = kernel.estimate_pose(&lengths, active, &pose, 20);
            assert!(fit.ok);
            kernel.kin.update(&fit.pose[..6]).unwrap();
            let mut proj = [[0.0; MAX_CABLES]; MAX_CABLES];
            assert!(parity_projector(&kernel, active, n, 6, &mut proj));
            let mut lin = [0.0; MAX_CABLES];
            linearized_leave_one_out(&kernel, &proj, active, n, &lengths, &mut lin);
            let mut lm = [0.0; MAX_CABLES];
            kernel.leave_one_out(&lengths, active, &fit.pose, &mut lm);
            for i in 0..n {
                assert!(
                    (lin[i] - lm[i]).abs() < 1e-4 + 0.1 * lm[i],
                    "trial {trial} cable {i}: linearized {} refitted {}",
                    lin[i],
                    lm[i]
                );
                if i == bad {
                    assert!(lin[i] < 0.005, "trial {trial} cable {i}: {}", lin[i]);
                }
            }
        }
    }

    /// Residual 5 of rigid bodies against independent oracles on `ipanema_2` (8 cables, 6
    /// DOF) at an off-centre position (identity orientation, where the rotation-vector rate is
    /// the angular velocity): geometric length rates of a random twist by central differences
    /// of the cable lengths (`Kinematics::update`, no structure matrix); (1) a reel-in fault
    /// `delta` on cable `j` alone: `rigid_parity`'s residual of `j` is `delta`, it explains the
    /// whole parity vector, and every cable's residual is the one of the twist fitted to the
    /// other cables (`twist_from_length_rates`); (2) intact cables stretching at
    /// `L tau_dot / (s EA)` with `s` drawn in `[EA_SCALE_MIN, EA_SCALE_MAX]` and the nominal
    /// stretch rates given: every residual lies inside its stretch band.
    #[test]
    fn rigid_parity_isolates_a_reel_in_and_bounds_the_stretch_rates() {
        #![allow(clippy::unwrap_used)]
        use cdpr_model::kinematics::Kinematics;
        let robot = cdpr_model::Robot::from_toml_path(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../configs/robots/ipanema_2.toml"
        ))
        .unwrap();
        let n = robot.n_cables();
        let mut kernel = Kernel::new(&robot).unwrap();
        let pose = [0.12, -0.08, 1.62, 0.0, 0.0, 0.0];
        kernel.kin.update(&pose).unwrap();
        let mut fd = Kinematics::new(&robot);
        let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
        let mut u = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let active = full_mask(n);
        let mut proj = [[0.0; MAX_CABLES]; MAX_CABLES];
        assert!(parity_projector(&kernel, active, n, 6, &mut proj));
        for trial in 0..20 {
            let mut xi = [0.0; 6];
            for (k, x) in xi.iter_mut().enumerate() {
                *x = (u() - 0.5) * if k < 3 { 2.0 } else { 1.0 };
            }
            // geometric length rates by central differences
            let h = 1e-6;
            let mut lg = [0.0; MAX_CABLES];
            let (mut xp, mut xm) = (pose, pose);
            for k in 0..6 {
                xp[k] += h * xi[k];
                xm[k] -= h * xi[k];
            }
            fd.update(&xp).unwrap();
            let lp: Vec<f64> = fd.lengths_m().to_vec();
            fd.update(&xm).unwrap();
            for i in 0..n {
                lg[i] = (lp[i] - fd.lengths_m()[i]) / (2.0 * h);
            }
            // (1) a reel-in of cable j, no stretch
            let j = trial % n;
            let delta = -0.05 - 0.1 * u();
            let mut lu = lg;
            lu[j] += delta;
            let zero = [0.0; MAX_CABLES];
            let (mut r, mut band, mut frac) =
                ([0.0; MAX_CABLES], [0.0; MAX_CABLES], [0.0; MAX_CABLES]);
            rigid_parity(&proj, active, n, &lu, &zero, &mut r, &mut band, &mut frac);
            assert!(
                (r[j] - delta).abs() < 1e-6,
                "trial {trial}: {} vs {delta}",
                r[j]
            );
            assert!(
                (frac[j] - 1.0).abs() < 1e-6,
                "trial {trial}: fraction {}",
                frac[j]
            );
            for i in 0..n {
                let mut tw = [0.0; MAX_DOF];
                let ok = twist_from_length_rates(
                    &kernel.kin,
                    &lu[..n],
                    active & !(1u16 << i),
                    &mut tw[..6],
                );
                assert!(matches!(ok, Ok(true)));
                let col = kernel.kin.structure_column(i);
                let loo = lu[i] + (0..6).map(|k| col[k] * tw[k]).sum::<f64>();
                assert!(
                    (r[i] - loo).abs() < 1e-6,
                    "trial {trial} cable {i}: {} vs {loo}",
                    r[i]
                );
                assert!(frac[i] <= 1.0 + 1e-9);
            }
            // (2) intact cables, stretch rates with an EA inside the declared range
            let mut s_nom = [0.0; MAX_CABLES];
            let mut lu = lg;
            for i in 0..n {
                let compliance = 3.0 / 40_000.0;
                s_nom[i] = compliance * (u() - 0.5) * 4000.0;
                let scale = EA_SCALE_MIN + u() * (EA_SCALE_MAX - EA_SCALE_MIN);
                // the geometric length is the unwound one plus the stretch
                lu[i] = lg[i] - s_nom[i] / scale;
            }
            rigid_parity(&proj, active, n, &lu, &s_nom, &mut r, &mut band, &mut frac);
            for i in 0..n {
                assert!(
                    r[i].abs() <= band[i] + 1e-9,
                    "trial {trial} cable {i}: {} band {}",
                    r[i],
                    band[i]
                );
                assert!(band[i] > 0.0);
            }
        }
    }

    /// A drum under piecewise-constant motor torque `T` and constant cable tension `tau`,
    /// integrated exactly over each period: `I w' + C w = T - r tau` gives
    /// `w1 = w_ss + (w0 - w_ss) exp(-C dt / I)`, `w_ss = (T - r tau) / C`.
    fn drum_step(c: &Winch, w0: f64, torque: f64, tau: f64, dt: f64) -> f64 {
        let w_ss = (torque - c.drum_radius_m * tau) / c.damping_nm_s_per_rad;
        w_ss + (w0 - w_ss) * (-c.damping_nm_s_per_rad * dt / c.inertia_kg_m2).exp()
    }

    /// The declared winch-uncertainty band contains the true tension: drums whose inertia,
    /// viscous damping and Coulomb friction are drawn inside the declared ranges, driven by a
    /// varying motor torque against a known tension, integrated by the exact solution of
    /// the drum ODE per period (the friction as a constant torque opposing the rate); the
    /// nominal one-sample and windowed estimates with their offsets bracket the true tension,
    /// and a band without uncertainty is the nominal estimate.
    #[test]
    fn declared_uncertainty_band_brackets_the_true_tension() {
        use crate::params::WinchUncertainty;
        let unc = WinchUncertainty::default();
        let nominal = Winch::new(0.15, 2.0, 0.5);
        let tension_max_n = 12_000.0;
        let dt = 1e-3;
        // deterministic draws inside the ranges (a small LCG)
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut u = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut worst_margin = f64::INFINITY;
        for _ in 0..40 {
            let si = unc.inertia_scale_min + u() * (unc.inertia_scale_max - unc.inertia_scale_min);
            let sc = unc.viscous_scale_min + u() * (unc.viscous_scale_max - unc.viscous_scale_min);
            let fc = u() * unc.coulomb_frac * nominal.drum_radius_m * tension_max_n;
            let plant = Winch::new(
                nominal.drum_radius_m,
                nominal.inertia_kg_m2 * si,
                nominal.damping_nm_s_per_rad * sc,
            );
            let tau = 300.0 + 1000.0 * u();
            let (amp, freq) = (200.0 + 400.0 * u(), 2.0 + 20.0 * u());
            let mut win = WinchWindow::default();
            let mut w = 5.0 * (u() - 0.5);
            let mut last_crossing = 0;
            win.push(0.0, w, None);
            for k in 0..2000 {
                let t_nm = nominal.drum_radius_m * tau + amp * (k as f64 * dt * freq).sin();
                // the friction of the period's starting direction, constant over the period
                // (exact solution); periods where the rate changes sign are not asserted (the
                // friction direction is not the one of the end rate) and neither are the
                // windows that contain one
                let friction = if w > 0.0 { fc } else { -fc };
                let w0 = w;
                w = drum_step(&plant, w, t_nm - friction, tau, dt);
                if w0 * w <= 0.0 {
                    last_crossing = k;
                }
                win.push(t_nm, w, Some(dt));
                if last_crossing == k {
                    continue;
                }
                // one-sample estimate: mean acceleration over the period
                let bdd = (w - w0) / dt;
                let est = nominal.tension_n(t_nm, w, bdd);
                let (lo, hi) = unc.tension_band_n(
                    nominal.inertia_kg_m2 * bdd / nominal.drum_radius_m,
                    nominal.damping_nm_s_per_rad * w / nominal.drum_radius_m,
                    w,
                    COULOMB_DEADBAND_RAD_S,
                    tension_max_n,
                );
                // the one-sample estimate uses the end-of-period rate for the damping term
                // (the plant's mean rate differs by the change over the period)
                let slack = plant.damping_nm_s_per_rad * (w - w0).abs() / nominal.drum_radius_m;
                assert!(
                    est + lo <= tau + slack + 1e-6 && tau <= est + hi + slack + 1e-6,
                    "one sample: {est} [{lo}, {hi}] vs {tau} (I x{si}, C x{sc}, F {fc})"
                );
                if k > 50 && k - last_crossing > MAX_WINDOW {
                    let mut dur = [0.0; WINDOWS.len()];
                    let mut est_w = [0.0; WINDOWS.len()];
                    let mut band = [(0.0, 0.0); WINDOWS.len()];
                    win.durations(&mut dur);
                    win.estimates(&nominal, &dur, &mut est_w);
                    win.upper_offsets(&nominal, &unc, tension_max_n, &dur, &mut band);
                    for k in 0..WINDOWS.len() {
                        let (lo, hi) = band[k];
                        assert!(
                            est_w[k] + lo <= tau + 1e-3 && tau <= est_w[k] + hi + 1e-3,
                            "window {}: {} [{lo}, {hi}] vs {tau}",
                            WINDOWS[k],
                            est_w[k]
                        );
                        worst_margin = worst_margin
                            .min(tau - est_w[k] - lo)
                            .min(est_w[k] + hi - tau);
                    }
                }
            }
        }
        assert!(worst_margin.is_finite());
        // no uncertainty: the band is the nominal estimate
        let none = WinchUncertainty::NONE;
        assert_eq!(
            none.tension_band_n(50.0, 20.0, 3.0, COULOMB_DEADBAND_RAD_S, 100.0),
            (0.0, 0.0)
        );
    }

    /// The windowed estimates recover the mean cable tension over each window from torque and
    /// rate alone (the stadium camera's winch), fall linearly after a cut (the window mean of
    /// a step), and keep their precision after the running sums were rebased (> 100 s).
    #[test]
    fn windowed_estimates_are_window_means_of_the_tension() {
        let c = Winch::new(0.15, 2.0, 0.5);
        let dt = 1e-3;
        let mut win = WinchWindow::default();
        let mut w = 0.0;
        win.push(0.0, w, None);
        let mut est = [0.0; WINDOWS.len()];
        let mut inv = [0.0; WINDOWS.len()];
        let torque = |k: usize| 22.5 + 30.0 * (k as f64 * 7e-3).sin();
        // intact, 120 s (rebases the running sums)
        let n = 120_000;
        for k in 0..n {
            let t = torque(k);
            w = drum_step(&c, w, t, 150.0, dt);
            win.push(t, w, Some(dt));
            if k == 50 || k == n - 1 {
                win.durations(&mut inv);
                win.estimates(&c, &inv, &mut est);
                for (m, e) in WINDOWS.iter().zip(est) {
                    // the trapezoid of the damping integral is the only approximation
                    assert!((e - 150.0).abs() < 1e-3, "window {m} at {k}: {e}");
                }
            }
        }
        assert!(win.cum_dt[win.head] < 2.0 * REBASE_S);
        // cut: the window means fall linearly over each window
        for k in 1..=MAX_WINDOW {
            let t = torque(n + k);
            w = drum_step(&c, w, t, 0.0, dt);
            win.push(t, w, Some(dt));
            win.durations(&mut inv);
            win.estimates(&c, &inv, &mut est);
            for (m, e) in WINDOWS.iter().zip(est) {
                let expect = 150.0 * (m.saturating_sub(k)) as f64 / *m as f64;
                assert!(
                    (e - expect).abs() < 1e-3,
                    "window {m}, {k} after the cut: {e}"
                );
            }
        }
        // an untrusted interval restarts the windows
        win.push(torque(0), w, None);
        win.durations(&mut inv);
        win.estimates(&c, &inv, &mut est);
        assert!(est.iter().all(|e| e.is_nan()));
    }
}
