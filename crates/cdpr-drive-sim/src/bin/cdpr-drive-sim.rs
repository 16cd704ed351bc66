//! `cdpr-drive-sim`: the simulated drive process. Loads a scenario (and its robot), then
//! runs [`cdpr_drive_sim::DriveSim`] at the scenario period on the wall clock, publishing
//! one `EncoderSample` per cycle over iceoryx2 and applying the latest guard command. At the
//! end (scenario duration, an `exit` fault, SIGINT / SIGTERM) it prints the ground truth as
//! one JSON line on stdout (and to `--truth-json FILE` if given).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use cdpr_drive_sim::{DriveSim, GroundTruth, Publish, Scenario};
use cdpr_wire::{DriveEndpoint, EncoderSample, TensionCommand};
use clap::Parser;
use iceoryx2::node::{Node, NodeWaitFailure};
use iceoryx2::service::ipc;

/// Simulated drive for cdpr-guard (iceoryx2).
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Scenario file (`configs/scenarios/*.toml`).
    #[arg(long)]
    scenario: PathBuf,
    /// Robot file; default: the scenario's `robot`.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// RNG seed; default: the scenario's `seed`.
    #[arg(long)]
    seed: Option<u64>,
    /// iceoryx2 service instance (`cdpr-guard/<instance>/...`).
    #[arg(long, default_value = cdpr_wire::ServiceNames::DEFAULT_INSTANCE)]
    instance: String,
    /// Also write the ground truth JSON to this file.
    #[arg(long)]
    truth_json: Option<PathBuf>,
    /// Override the scenario duration, s.
    #[arg(long)]
    duration_s: Option<f64>,
    /// Re-target the scenario's first cable cut to this cable (0-based, robot file order).
    #[arg(long)]
    cut_cable: Option<usize>,
    /// With `--cut-cable`: also move that cut to this time, s.
    #[arg(long, requires = "cut_cable")]
    cut_at_s: Option<f64>,
}

fn emit(truth: &GroundTruth, path: Option<&PathBuf>) {
    match serde_json::to_string(truth) {
        Ok(js) => {
            println!("{js}");
            if let Some(p) = path
                && let Err(e) = std::fs::write(p, js.as_bytes())
            {
                eprintln!("cdpr-drive-sim: writing {}: {e}", p.display());
            }
        }
        Err(e) => eprintln!("cdpr-drive-sim: ground truth JSON: {e}"),
    }
}

/// Sleeps `d` on the node; true only for a termination request (SIGINT / SIGTERM). A sleep
/// cut short by another signal (e.g. SIGCONT after a SIGSTOP freeze) is not a stop request:
/// iceoryx2 reports it as `Interrupt`, so the pending termination flag is checked again.
fn stop_requested(node: &Node<ipc::Service>, d: Duration) -> bool {
    match node.wait(d) {
        Ok(()) => false,
        Err(NodeWaitFailure::TerminationRequest) => true,
        Err(NodeWaitFailure::Interrupt) => cdpr_wire::termination_requested(node),
    }
}

fn run(args: &Args) -> Result<i32, Box<dyn std::error::Error>> {
    cdpr_wire::quiet_iceoryx2_logs();
    let mut sc = Scenario::from_toml_path(&args.scenario)?;
    if let Some(d) = args.duration_s {
        sc.duration_s = d;
    }
    if let Some(c) = args.cut_cable {
        sc = sc.with_cut_cable(c, args.cut_at_s)?;
    }
    let robot_path = args.robot.clone().unwrap_or_else(|| sc.robot_path.clone());
    let robot = cdpr_model::Robot::from_toml_path(&robot_path)?;
    let mut sim = DriveSim::new(&robot, &sc, args.seed.unwrap_or(sc.seed))?;
    sim.set_session_id(cdpr_wire::new_session_id());
    let ep = DriveEndpoint::new(&args.instance, "cdpr-drive-sim", robot.config_hash())?;
    eprintln!(
        "cdpr-drive-sim: scenario {} robot {} session {:016x} instance {}",
        sc.name,
        robot.name(),
        sim.session_id(),
        args.instance
    );

    let period = Duration::from_secs_f64(sc.period_s);
    let mut sample = EncoderSample::ZERO;
    let mut latest = TensionCommand::ZERO;
    let mut rx = TensionCommand::ZERO;
    let mut next = Instant::now();
    let code = loop {
        let mut have = false;
        while ep.receive_command(&mut rx)? {
            sim.count_received(&rx);
            latest = rx;
            have = true;
        }
        let rep = sim.step_at(
            have.then_some(&latest),
            cdpr_wire::monotonic_ns(),
            &mut sample,
        );
        match rep.publish {
            Publish::Send => ep.publish_sample(&sample)?,
            Publish::SendTwice => {
                ep.publish_sample(&sample)?;
                ep.publish_sample(&sample)?;
            }
            Publish::Skip => {}
        }
        if rep.late {
            ep.publish_sample(sim.late_sample())?; // reorder fault: after its successor
        }
        if let Some(c) = rep.exit {
            break c;
        }
        if rep.done {
            break 0;
        }
        next += period;
        let now = Instant::now();
        if next > now {
            if stop_requested(ep.node(), next - now) {
                break 0; // SIGINT / SIGTERM: clean stop
            }
        } else if now - next > period * 20 {
            next = now; // fell far behind (machine stalled): do not burst
        }
    };
    emit(sim.truth(), args.truth_json.as_ref());
    Ok(code)
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(0) => ExitCode::SUCCESS,
        Ok(c) => ExitCode::from(u8::try_from(c).unwrap_or(1)),
        Err(e) => {
            eprintln!("cdpr-drive-sim: {e}");
            ExitCode::from(2)
        }
    }
}
