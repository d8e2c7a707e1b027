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
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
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
