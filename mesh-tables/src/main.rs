//! `canid-mesh-tables`: offline tools.

use canid_firmware::FirmwareConfig;
use canid_host_sim::integrator::Tolerances;
use canid_host_sim::{Model, SimConfig};
use canid_mesh_tables::limit_cycle::{crude_apex, settle_guess};
use canid_mesh_tables::{find_limit_cycle, LimitCycle, NewtonSettings};
use canid_shared::{ControllerId, ModelParams};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "canid-mesh-tables",
    about = "canid offline tools: limit cycles (meshing and sweeps follow)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Find the apex-to-apex fixed point of each of the seven controllers by
    /// Newton-Raphson and the eigenvalues of the Poincare map's Jacobian.
    LimitCycle {
        /// Where to write the JSON.
        #[arg(long, default_value = "results/limit-cycles.json")]
        out: PathBuf,
        /// Control rate, Hz.
        #[arg(long, default_value_t = 1000.0)]
        rate: f64,
    },
    /// Mesh the reachable apex states (paper Alg. 1) and write the compact
    /// table the planner and the firmware read.
    Mesh {
        /// Distance threshold d_thr of eq. (1), in units of sigma.
        #[arg(long, default_value_t = 0.5)]
        dthr: f64,
        /// Where to write the table.
        #[arg(long, default_value = "mesh-tables/tables/canid8.mesh")]
        out: PathBuf,
        /// The limit-cycle file whose u1 fixed point seeds the mesh.
        #[arg(long, default_value = canid_host_sim::cycles::DEFAULT_PATH)]
        limit_cycles: PathBuf,
    },
}

struct Bar(indicatif::ProgressBar);

impl canid_mesh_tables::mesh::Progress for Bar {
    fn update(&self, done: u64, total: u64, nodes: usize) {
        self.0.set_length(total);
        self.0.set_position(done);
        self.0.set_message(format!("{nodes} nodes"));
    }
}

fn mesh(dthr: f64, out: PathBuf, limit_cycles: PathBuf) -> Result<(), String> {
    use canid_mesh_tables::mesh::{generate, pilot_scaling, StepContext};
    if !(dthr.is_finite() && dthr > 0.0 && dthr <= 100.0) {
        return Err(format!("--dthr {dthr}: must be above 0 and at most 100"));
    }
    let seed = canid_host_sim::cycles::load_fixed_point(&limit_cycles, "u1")?;
    let ctx = StepContext {
        model: Model::new(ModelParams::CANID),
        config: SimConfig::default(),
        firmware: FirmwareConfig::default(),
        rate: 1000.0,
    };
    let start = std::time::Instant::now();
    let (mean, sigma) = pilot_scaling(&ctx, &seed);
    let pilot_s = start.elapsed().as_secs_f64();
    let bar = indicatif::ProgressBar::new(7);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} steps, {msg}")
            .map_err(|e| e.to_string())?,
    );
    let mesh = generate(&ctx, &seed, dthr, mean, sigma, &Bar(bar.clone()))?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let bytes = canid_shared::mesh_table::encode(&mesh.table_contents()).map_err(|e| e.to_string())?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(&out, &bytes).map_err(|e| format!("{}: {e}", out.display()))?;
    println!("d_thr {dthr}: {} nodes, {} transitions, {:.1}% fail", mesh.nodes.len(), mesh.transitions.len(), 100.0 * mesh.failure_fraction());
    println!("mean hip advance mu_dx {:.4} m", mesh.mean_hip_advance());
    println!("wall time {wall:.1} s ({pilot_s:.1} s pilot for sigma) on {} threads", rayon::current_num_threads());
    println!("table {} bytes ({:.1} KiB) -> {}", bytes.len(), bytes.len() as f64 / 1024.0, out.display());
    let own = mesh.own_sigma();
    println!("{:<8} {:>12} {:>12}", "", "sigma pilot", "sigma mesh");
    for (k, name) in canid_host_sim::ApexState::NAMES.iter().enumerate() {
        println!("{name:<8} {:>12.4e} {:>12.4e}", mesh.sigma[k], own[k]);
    }
    Ok(())
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Mesh {
            dthr,
            out,
            limit_cycles,
        } => mesh(dthr, out, limit_cycles),
        Command::LimitCycle { out, rate } => {
            if !(rate.is_finite() && (100.0..=100_000.0).contains(&rate)) {
                return Err(format!("--rate {rate}: must be between 100 and 100000 Hz"));
            }
            let model = Model::new(ModelParams::CANID);
            // Newton needs the map smooth well below its tolerance: integrate
            // far tighter than the closed-loop default.
            let config = SimConfig {
                tolerances: Tolerances {
                    relative: 1e-10,
                    absolute: 1e-12,
                    ..Tolerances::default()
                },
                ..SimConfig::default()
            };
            let firmware = FirmwareConfig::default();
            let settings = NewtonSettings {
                control_rate_hz: rate,
                ..NewtonSettings::default()
            };
            let start = std::time::Instant::now();
            let crude = crude_apex(&model, ControllerId::PRIMARY);
            let guess = settle_guess(
                &model,
                &config,
                &firmware,
                ControllerId::PRIMARY,
                &crude,
                30,
                rate,
            )
            .map_err(|e| format!("u1 fell from the crude initial guess: {e}"))?;
            let primary = find_limit_cycle(
                &model,
                &config,
                &firmware,
                ControllerId::PRIMARY,
                &guess,
                &settings,
            );
            let mut cycles: Vec<LimitCycle> = vec![primary.clone()];
            for id in ControllerId::all().skip(1) {
                // Newton from u1's fixed point, and from where the maneuver
                // settles when run 30 steps from there without falling. A
                // maneuver may have more than one fixed point: keep a stable
                // one first, then a converged one, then the smaller residual.
                let rank = |c: &LimitCycle| (c.stable, c.converged, -c.residual);
                let mut best = find_limit_cycle(
                    &model,
                    &config,
                    &firmware,
                    id,
                    &primary.fixed_point,
                    &settings,
                );
                if let Ok(settled) = settle_guess(
                    &model,
                    &config,
                    &firmware,
                    id,
                    &primary.fixed_point,
                    30,
                    rate,
                ) {
                    let other =
                        find_limit_cycle(&model, &config, &firmware, id, &settled, &settings);
                    if rank(&other).partial_cmp(&rank(&best)) == Some(std::cmp::Ordering::Greater) {
                        best = other;
                    }
                }
                cycles.push(best);
            }
            println!(
                "{:<6} {:>22} {:>5} {:>9} {:>7} {:>7} {:>7} {:>8} {:>6}",
                "name", "u_deg", "conv", "residual", "v m/s", "step m", "T s", "|l|max", "stable"
            );
            for c in &cycles {
                println!(
                    "{:<6} {:>22} {:>5} {:>9.1e} {:>7.3} {:>7.3} {:>7.4} {:>8.3} {:>6}{}",
                    c.name,
                    format!("{:?}", c.u_deg),
                    c.converged,
                    c.residual,
                    c.flight_velocity_mps,
                    c.step_length_m,
                    c.period_s,
                    c.eigenvalue_abs.first().copied().unwrap_or(f64::NAN),
                    c.stable,
                    c.failure
                        .as_deref()
                        .map(|f| format!("  ({f})"))
                        .unwrap_or_default()
                );
            }
            if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            let json = serde_json::to_string_pretty(&cycles).map_err(|e| e.to_string())?;
            std::fs::write(&out, json + "\n").map_err(|e| format!("{}: {e}", out.display()))?;
            println!(
                "wrote {} in {:.1} s",
                out.display(),
                start.elapsed().as_secs_f64()
            );
            if !cycles[0].stable {
                return Err("u1 did not come out stable".into());
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
