//! `canid-host-sim`: run the firmware in closed loop with the 8-DOF simulator.
//!
//! Exit status: 0 when every step was completed, 3 when the robot fell (the
//! reason is printed), 2 for bad arguments (clap's usage errors), 1 for
//! I/O and input-file errors.

use canid_firmware::FirmwareConfig;
use canid_firmware::{Navigator, PlanMode, PlannerConfig};
use canid_host_sim::closed_loop::{com_position, com_velocity, load_table, ClosedLoop, StepRecord};
use canid_host_sim::output::{plot_run, trajectory_csv};
use canid_host_sim::{cycles, Gap, Leg, Model, SimConfig, Terrain};
use canid_shared::{ControllerId, ModelParams};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "canid-host-sim",
    about = "canid: 8-DOF bounding simulator with the firmware in the loop"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Bound in closed loop from the u1 limit cycle; print a table per step and
    /// write trajectory.csv and bound.png.
    Bound {
        /// Number of apex-to-apex steps.
        #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        steps: u32,
        /// Output directory.
        #[arg(long, default_value = "runs/bound")]
        out: PathBuf,
        /// A gap ahead: X_NEAR:WIDTH in metres, X_NEAR measured from the front toe
        /// at the start apex (repeatable).
        #[arg(long, value_parser = parse_gap)]
        gap: Vec<(f64, f64)>,
        /// Firmware control rate, Hz.
        #[arg(long, default_value_t = 1000.0, value_parser = parse_rate)]
        rate: f64,
        /// Controllers for the first steps, comma separated (u1, rl+5, rl-5,
        /// fl+5, fl-5, f+2, f-2); u1 afterwards.
        #[arg(long, value_delimiter = ',', value_parser = parse_controller)]
        plan: Vec<ControllerId>,
        /// The limit-cycle file to start from.
        #[arg(long, default_value = cycles::DEFAULT_PATH)]
        limit_cycles: PathBuf,
        /// The mesh table the firmware plans with when a gap is ahead.
        #[arg(long, default_value = DEFAULT_MESH)]
        mesh: PathBuf,
        /// Plan once when the gap comes into view and run the plan open loop
        /// (the paper's way) instead of replanning at every apex.
        #[arg(long)]
        open_loop: bool,
    },
}

/// The committed mesh table.
const DEFAULT_MESH: &str = "mesh-tables/tables/canid8.mesh";

fn parse_gap(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("'{s}': expected X_NEAR:WIDTH, e.g. 1.0:0.3"))?;
    let x_near: f64 = a
        .trim()
        .parse()
        .map_err(|_| format!("'{a}': X_NEAR is not a number"))?;
    let width: f64 = b
        .trim()
        .parse()
        .map_err(|_| format!("'{b}': WIDTH is not a number"))?;
    if !(x_near.is_finite() && (0.0..=100.0).contains(&x_near)) {
        return Err(format!("X_NEAR {x_near}: must be between 0 and 100 m"));
    }
    if !(width.is_finite() && width > 0.0 && width <= 10.0) {
        return Err(format!("WIDTH {width}: must be above 0 and at most 10 m"));
    }
    Ok((x_near, width))
}

fn parse_rate(s: &str) -> Result<f64, String> {
    let r: f64 = s.parse().map_err(|_| format!("'{s}': not a number"))?;
    if r.is_finite() && (100.0..=100_000.0).contains(&r) {
        Ok(r)
    } else {
        Err(format!(
            "{r} Hz: the control rate must be between 100 and 100000 Hz"
        ))
    }
}

fn parse_controller(s: &str) -> Result<ControllerId, String> {
    ControllerId::from_name(s.trim()).map_err(|e| format!("'{s}': {e}"))
}

fn print_row(model: &Model, index: usize, s: &StepRecord) {
    let com = com_position(model, &s.end);
    let v = com_velocity(model, &s.end);
    let foothold = |leg: Leg| {
        s.footholds
            .iter()
            .find(|f| f.leg == leg)
            .map(|f| format!("{:.3}", f.position[0]))
            .unwrap_or_else(|| "-".into())
    };
    canid_host_sim::say!(
        "{:>4} {:>8.4} {:>6} {:>9.4} {:>8.4} {:>8.4} {:>9} {:>9} {:>6.2}",
        index + 1,
        s.end_time,
        s.controller.name(),
        com[1],
        v[0],
        s.hip_advance(),
        foothold(Leg::Rear),
        foothold(Leg::Front),
        s.max_friction_ratio,
    );
}

enum Outcome {
    Completed,
    Fell,
}

struct BoundArgs {
    steps: u32,
    out: PathBuf,
    gaps: Vec<(f64, f64)>,
    rate: f64,
    plan: Vec<ControllerId>,
    limit_cycles: PathBuf,
    mesh: PathBuf,
    open_loop: bool,
}

fn bound(a: BoundArgs) -> Result<Outcome, String> {
    let BoundArgs {
        steps,
        out,
        gaps,
        rate,
        plan,
        limit_cycles,
        mesh,
        open_loop,
    } = a;
    let start = cycles::load_fixed_point(&limit_cycles, "u1")?;
    let model = Model::new(ModelParams::CANID);
    let start_state = start.to_state(0.0);
    let front_toe_x =
        model.toe_position(Leg::Front, &canid_host_sim::model::split(&start_state).0)[0];
    let terrain = Terrain::with_gaps(
        gaps.iter()
            .map(|(x_near, width)| Gap {
                start: front_toe_x + x_near,
                width: *width,
            })
            .collect(),
    );
    let first = plan.first().copied().unwrap_or(ControllerId::PRIMARY);
    let mut cl = ClosedLoop::new(
        model.clone(),
        terrain.clone(),
        SimConfig::default(),
        &FirmwareConfig::default(),
        &start,
        first,
        rate,
    )
    .with_trajectory();
    if !gaps.is_empty() {
        let table = load_table(&mesh)?;
        let mode = if open_loop {
            PlanMode::OpenLoop
        } else {
            PlanMode::Replan
        };
        canid_host_sim::say!(
            "planning with {} ({} nodes), {}",
            mesh.display(),
            table.node_count(),
            if open_loop {
                "open loop (plan once)"
            } else {
                "replanning at every apex"
            }
        );
        cl = cl.with_navigator(Box::new(Navigator::new(
            table,
            PlannerConfig::default(),
            mode,
        )));
    }
    if plan.len() > 1 {
        cl.firmware
            .schedule_mut()
            .set(&plan[1..])
            .map_err(|e| format!("--plan: {e}"))?;
    }
    for g in terrain.gaps() {
        canid_host_sim::say!(
            "gap from x = {:.3} m to {:.3} m (front toe starts at {front_toe_x:.3} m)",
            g.start,
            g.end()
        );
    }
    canid_host_sim::say!(
        "{:>4} {:>8} {:>6} {:>9} {:>8} {:>8} {:>9} {:>9} {:>6}",
        "step",
        "t_apex s",
        "ctrl",
        "apex y m",
        "vx m/s",
        "step m",
        "rear x m",
        "front x m",
        "|fx/fy|"
    );
    let wall = std::time::Instant::now();
    let mut records = Vec::new();
    let mut outcome = Outcome::Completed;
    for k in 0..steps as usize {
        match cl.run_step() {
            Ok(s) => {
                print_row(&model, k, &s);
                records.push(s);
            }
            Err(failure) => {
                canid_host_sim::say!(
                    "step {}: FELL at t = {:.4} s: {failure}",
                    k + 1,
                    cl.sim.state.time
                );
                outcome = Outcome::Fell;
                break;
            }
        }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    if let Some(nav) = cl.firmware.planner().0.as_deref() {
        let st = nav.stats;
        canid_host_sim::say!(
            "navigator: {} plans, {} searches without a plan{}",
            st.plans,
            st.no_plans,
            st.last_failure
                .map(|f| format!(" (last: {f})"))
                .unwrap_or_default()
        );
    }
    let sim_s = cl.sim.state.time;
    let (accepted, rejected, evaluations) = cl.sim.integrator_stats();
    canid_host_sim::say!(
        "simulated {sim_s:.3} s in {wall_s:.3} s wall: {:.0}x real time ({accepted} steps, {rejected} rejected, {evaluations} model evaluations, with per-tick logging)",
        sim_s / wall_s.max(1e-9)
    );
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let samples = cl.trajectory.take().unwrap_or_default();
    let csv_path = out.join("trajectory.csv");
    std::fs::write(&csv_path, trajectory_csv(&samples))
        .map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let png_path = out.join("bound.png");
    plot_run(&png_path, &model, &samples, &records, &terrain)?;
    canid_host_sim::say!("wrote {} and {}", csv_path.display(), png_path.display());
    Ok(outcome)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bound {
            steps,
            out,
            gap,
            rate,
            plan,
            limit_cycles,
            mesh,
            open_loop,
        } => bound(BoundArgs {
            steps,
            out,
            gaps: gap,
            rate,
            plan,
            limit_cycles,
            mesh,
            open_loop,
        }),
    };
    match result {
        Ok(Outcome::Completed) => ExitCode::SUCCESS,
        Ok(Outcome::Fell) => ExitCode::from(3),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
