//! Thesis Table 3 reproduced: N random failure points inside and N outside the residual
//! workspace, N_v random failure velocities each (|v| uniform in [0, v_f,max), direction
//! uniform on the sphere), all three landing strategies; mean and standard deviation of the
//! conservative T and of the compute time. A second pass verifies every plan exactly on a
//! 10 ms grid and a 1 % random sample on a 1 ms grid.
//!
//! `cargo run --release -p recovery-ellipse --bin ellipse-campaign -- --n 10000 --nv 100`
//! (`--config configs/robots/stadium_uneven.toml` for the general layout, D.13).

#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use recovery_ellipse::{
    EllipseGeometry, EllipsePlanner, Landing, PlannerSettings, Strategy, verify_plan,
};

#[derive(Parser, Debug)]
#[command(about = "Table 3 campaign of the elliptical recovery (thesis 5.4)")]
struct Args {
    /// Failure points inside (and, separately, outside) the residual workspace.
    #[arg(long, default_value_t = 10_000)]
    n: usize,
    /// Random failure velocities per point.
    #[arg(long, default_value_t = 100)]
    nv: usize,
    /// Robot description.
    #[arg(long, default_value = "configs/robots/stadium_camera.toml")]
    config: PathBuf,
    /// Broken cable (0-based, config order).
    #[arg(long, default_value_t = 3)]
    broken: usize,
    /// Seed.
    #[arg(long, default_value_t = 2026)]
    seed: u64,
    /// Skip the verification pass.
    #[arg(long)]
    no_verify: bool,
}

#[derive(Clone, Copy, Default)]
struct Acc {
    n: u64,
    sum: f64,
    sum2: f64,
}
impl Acc {
    fn add(&mut self, x: f64) {
        self.n += 1;
        self.sum += x;
        self.sum2 += x * x;
    }
    fn merge(mut self, o: Self) -> Self {
        self.n += o.n;
        self.sum += o.sum;
        self.sum2 += o.sum2;
        self
    }
    fn mean_std(&self) -> (f64, f64) {
        let n = self.n.max(1) as f64;
        let m = self.sum / n;
        (m, (self.sum2 / n - m * m).max(0.0).sqrt())
    }
}

/// Log-binned histogram of compute times (1 us .. 100 ms, 40 bins per decade) for medians
/// that are robust to preemption on a loaded machine.
#[derive(Clone, Copy)]
struct Hist {
    bins: [u64; 200],
}
impl Default for Hist {
    fn default() -> Self {
        Self { bins: [0; 200] }
    }
}
impl Hist {
    fn add(&mut self, t_s: f64) {
        let b = ((t_s / 1e-6).max(1.0).log10() * 40.0) as usize;
        self.bins[b.min(199)] += 1;
    }
    fn merge(mut self, o: Self) -> Self {
        for (a, b) in self.bins.iter_mut().zip(o.bins.iter()) {
            *a += b;
        }
        self
    }
    /// Quantile in ms (bin centre).
    fn quantile_ms(&self, q: f64) -> f64 {
        let n: u64 = self.bins.iter().sum();
        let target = (q * n as f64).ceil() as u64;
        let mut acc = 0;
        for (i, &c) in self.bins.iter().enumerate() {
            acc += c;
            if acc >= target.max(1) {
                return 1e-3 * 10f64.powf((i as f64 + 0.5) / 40.0);
            }
        }
        f64::NAN
    }
}

#[derive(Clone, Copy, Default)]
struct Stats {
    t: [Acc; 3],
    tc_ms: [Acc; 3],
    tc_hist: [Hist; 3],
    infeasible: [u64; 3],
    verified: [u64; 3],
    passed: [u64; 3],
    verified_fine: u64,
    passed_fine: u64,
}
impl Stats {
    fn merge(mut self, o: Self) -> Self {
        for k in 0..3 {
            self.t[k] = self.t[k].merge(o.t[k]);
            self.tc_ms[k] = self.tc_ms[k].merge(o.tc_ms[k]);
            self.tc_hist[k] = self.tc_hist[k].merge(o.tc_hist[k]);
            self.infeasible[k] += o.infeasible[k];
            self.verified[k] += o.verified[k];
            self.passed[k] += o.passed[k];
        }
        self.verified_fine += o.verified_fine;
        self.passed_fine += o.passed_fine;
        self
    }
}

/// Random failure point (canonical), inside or outside the residual triangle.
fn random_point(rng: &mut ChaCha8Rng, pl: &EllipsePlanner, inside: bool) -> [f64; 3] {
    let (c, lim) = (pl.canonical(), pl.limits());
    loop {
        let p = [
            c.lo[0] + (c.hi[0] - c.lo[0]) * rng.random::<f64>(),
            c.lo[1] + (c.hi[1] - c.lo[1]) * rng.random::<f64>(),
            c.lo[2] + (lim.z_hi - c.lo[2]) * rng.random::<f64>(),
        ];
        let is_in = (0..3).all(|j| c.l_j(j, p[0], p[1]) > 0.0);
        if is_in == inside && recovery_ellipse::limits::inside_box(c, lim, p) {
            return p;
        }
    }
}

fn random_velocity(rng: &mut ChaCha8Rng, vmax: f64) -> [f64; 3] {
    let z = 2.0 * rng.random::<f64>() - 1.0;
    let th = std::f64::consts::TAU * rng.random::<f64>();
    let s = (1.0 - z * z).sqrt();
    let v = vmax * rng.random::<f64>();
    [v * s * th.cos(), v * s * th.sin(), v * z]
}

fn run_point(
    pl: &EllipsePlanner,
    seed: u64,
    idx: u64,
    inside: bool,
    nv: usize,
    verify: bool,
) -> Stats {
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed ^ idx.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ u64::from(inside),
    );
    let p = random_point(&mut rng, pl, inside);
    let vmax = recovery_ellipse::limits::v_f_max(pl.canonical(), pl.limits(), p);
    let mut st = Stats::default();
    let bounds = pl.verify_bounds();
    for _ in 0..nv {
        let v = random_velocity(&mut rng, vmax);
        let t0 = Instant::now();
        let bar = pl.select_canonical(p, v, Strategy::Barycenter);
        let t1 = Instant::now();
        let heu = pl.select_canonical(p, v, Strategy::Heuristic);
        let t2 = Instant::now();
        let mut seeds = [Landing {
            pc: [0.0; 3],
            t_min_s: f64::INFINITY,
        }; 2];
        let mut ns = 0;
        for l in [bar, heu].iter().flatten() {
            seeds[ns] = *l;
            ns += 1;
        }
        let tv = pl.select_three_var_seeded(p, v, &seeds[..ns]);
        let t3 = Instant::now();
        // 3Var compute time includes its seeds (barycenter + heuristic), as it needs them.
        let tc = [
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t0).as_secs_f64(),
        ];
        for (k, r) in [bar, heu, tv].iter().enumerate() {
            st.tc_ms[k].add(tc[k] * 1e3);
            st.tc_hist[k].add(tc[k]);
            match r {
                Ok(l) => {
                    st.t[k].add(l.t_min_s);
                    if let Some(plan) = verify
                        .then(|| pl.plan_from_landing(p, v, l, None))
                        .flatten()
                    {
                        st.verified[k] += 1;
                        let rep = verify_plan(&plan, &bounds, 1e-2);
                        st.passed[k] += u64::from(rep.pass);
                        if !rep.pass {
                            // printed for diagnosis (offline tool): canonical state and report
                            eprintln!(
                                "verification failed: strategy {k} p {p:?} v {v:?} landing {l:?} report {rep:?}"
                            );
                        }
                        if rng.random::<f64>() < 0.01 {
                            st.verified_fine += 1;
                            st.passed_fine += u64::from(verify_plan(&plan, &bounds, 1e-3).pass);
                        }
                    }
                }
                Err(_) => st.infeasible[k] += 1,
            }
        }
    }
    st
}

/// CPU time (user + system) of the whole process so far, s (Linux `/proc/self/stat`, in
/// scheduler ticks of 10 ms; `NaN` elsewhere). With other processes on the machine the wall
/// time overstates the cost; CPU time / cores is what an idle machine would take.
fn process_cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // fields after the ")" of the command name: state is field 3, utime 14, stime 15
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|x| x.parse().ok())
        .collect();
    if f.len() == 2 {
        (f[0] + f[1]) / 100.0
    } else {
        f64::NAN
    }
}

/// Returns the stats, the wall time and the process CPU time of the pass, s.
fn run(pl: &EllipsePlanner, args: &Args, inside: bool, verify: bool) -> (Stats, f64, f64) {
    let pb = ProgressBar::new(args.n as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix:>14} [{elapsed_precise}] {wide_bar} {pos}/{len} pts (eta {eta})",
    ) {
        pb.set_style(style);
    }
    pb.set_prefix(format!(
        "{}{}",
        if inside { "IN" } else { "OUT" },
        if verify { " verify" } else { " plan" }
    ));
    let done = AtomicU64::new(0);
    let cpu0 = process_cpu_s();
    let t0 = Instant::now();
    let st = (0..args.n as u64)
        .into_par_iter()
        .map(|i| {
            let s = run_point(pl, args.seed, i, inside, args.nv, verify);
            if done.fetch_add(1, Ordering::Relaxed).is_multiple_of(64) {
                pb.set_position(done.load(Ordering::Relaxed));
            }
            s
        })
        .reduce(Stats::default, Stats::merge);
    pb.finish();
    (st, t0.elapsed().as_secs_f64(), process_cpu_s() - cpu0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let robot = cdpr_model::Robot::from_toml_path(&args.config)?;
    let geo = EllipseGeometry::from_robot(&robot, args.broken, None)?;
    let pl = EllipsePlanner::new(geo, PlannerSettings::thesis(geo.planar))?;
    println!(
        "robot {} (broken cable {}), z_max = {:.3} m, N = {}, N_v = {}, threads = {}",
        robot.name(),
        args.broken,
        pl.z_max_in_world(),
        args.n,
        args.nv,
        rayon::current_num_threads()
    );
    let names = ["Bar", "Heu", "3Var"];
    let mut total_plan_s = 0.0;
    let mut total_plan_cpu_s = 0.0;
    let states = (args.n * args.nv) as f64;
    for inside in [true, false] {
        let (st, wall, cpu) = run(&pl, &args, inside, false);
        total_plan_s += wall;
        total_plan_cpu_s += cpu;
        let side = if inside { "IN " } else { "OUT" };
        println!(
            "{side} planning wall time {wall:.1} s, CPU time {cpu:.1} s ({:.1} us per state, all 3 strategies) for {} states",
            1e6 * cpu / states,
            args.n * args.nv
        );
        println!(
            "{side}          {:>22} {:>22} {:>22}",
            names[0], names[1], names[2]
        );
        let row = |f: &dyn Fn(usize) -> String| (0..3).map(f).collect::<Vec<_>>().join(" ");
        println!(
            "{side} T_min [s] {}",
            row(&|k| {
                let (m, s) = st.t[k].mean_std();
                format!("{:>22}", format!("{m:.2} ({s:.2})"))
            })
        );
        println!(
            "{side} t_c [ms]  {}",
            row(&|k| {
                let (m, s) = st.tc_ms[k].mean_std();
                format!("{:>22}", format!("{m:.4} ({s:.4})"))
            })
        );
        println!(
            "{side} t_c median/p99 [ms] {}",
            row(&|k| format!(
                "{:>22}",
                format!(
                    "{:.4} / {:.4}",
                    st.tc_hist[k].quantile_ms(0.5),
                    st.tc_hist[k].quantile_ms(0.99)
                )
            ))
        );
        println!(
            "{side} no plan   {}",
            row(&|k| format!("{:>22}", st.infeasible[k]))
        );
        println!(
            "{side} planned   {}",
            row(&|k| format!(
                "{:>22}",
                format!("{:.1} %", 100.0 * (1.0 - st.infeasible[k] as f64 / states))
            ))
        );
        if !args.no_verify {
            let (sv, vwall, vcpu) = run(&pl, &args, inside, true);
            println!("{side} verification wall time {vwall:.1} s, CPU time {vcpu:.1} s");
            println!(
                "{side} 10 ms grid pass {}",
                row(&|k| format!("{:>22}", format!("{}/{}", sv.passed[k], sv.verified[k])))
            );
            println!(
                "{side} 1 ms grid (1% sample) pass {}/{}",
                sv.passed_fine, sv.verified_fine
            );
        }
    }
    let cores = rayon::current_num_threads() as f64;
    println!(
        "total planning wall time {total_plan_s:.1} s, CPU time {total_plan_cpu_s:.1} s = {:.1} s on {cores} idle cores",
        total_plan_cpu_s / cores
    );
    Ok(())
}
