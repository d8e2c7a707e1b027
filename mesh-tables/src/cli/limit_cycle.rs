//! `limit-cycle`: the eight controllers' fixed points and their stability.

use super::arguments::parse_positive;
use canid_firmware::FirmwareConfig;
use canid_mesh_tables::limit_cycle::{crude_apex, settle_guess};
use canid_mesh_tables::{find_limit_cycle, LimitCycle, MeshToolError, NewtonSettings};
use canid_plant::{Model, SimConfig};
use canid_shared::{ControllerId, ModelParams};
use std::path::PathBuf;

/// Find the apex-to-apex fixed point of each of the eight controllers by
/// Newton-Raphson and the eigenvalues of the Poincare map's Jacobian.
#[derive(clap::Args)]
pub struct LimitCycleArgs {
    /// Where to write the JSON.
    #[arg(long, default_value = "results/limit-cycles.json")]
    out: PathBuf,
    /// Relative finite-difference step of the Jacobian.
    #[arg(long, default_value_t = NewtonSettings::default().fd_step, value_parser = parse_positive)]
    fd_step: f64,
    /// Newton stops when max |P(x) - x| is below this.
    #[arg(long, default_value_t = NewtonSettings::default().tolerance, value_parser = parse_positive)]
    tolerance: f64,
}

/// Runs `limit-cycle`: writes the cycles, then fails with
/// [`MeshToolError::Unstable`] when u1's came out unstable.
pub fn run(args: LimitCycleArgs) -> Result<(), MeshToolError> {
    let LimitCycleArgs {
        out,
        fd_step,
        tolerance,
    } = args;
    super::check_output_file(&out)?;
    let model = Model::new(ModelParams::CANID);
    // Newton needs the map smooth well below its tolerance: the
    // reference integrator, far tighter than the closed-loop default.
    let config = SimConfig::reference();
    let firmware = FirmwareConfig::default();
    let settings = NewtonSettings {
        fd_step,
        tolerance,
        ..NewtonSettings::default()
    };
    let start = std::time::Instant::now();
    let bar = super::progress_bar(ControllerId::all().count() as u64, "controllers")?;
    let crude = crude_apex(&model, ControllerId::PRIMARY);
    let guess = settle_guess(
        &model,
        &config,
        &firmware,
        ControllerId::PRIMARY,
        &crude,
        30,
    )
    .map_err(MeshToolError::Fell)?;
    let primary = find_limit_cycle(
        &model,
        &config,
        &firmware,
        ControllerId::PRIMARY,
        &guess,
        &settings,
    );
    bar.inc(1);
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
        if let Ok(settled) = settle_guess(&model, &config, &firmware, id, &primary.fixed_point, 30)
        {
            let other = find_limit_cycle(&model, &config, &firmware, id, &settled, &settings);
            if rank(&other).partial_cmp(&rank(&best)) == Some(std::cmp::Ordering::Greater) {
                best = other;
            }
        }
        cycles.push(best);
        bar.inc(1);
    }
    bar.finish_and_clear();
    canid_host_sim::say!(
        "{:<6} {:>22} {:>5} {:>9} {:>7} {:>7} {:>7} {:>8} {:>15} {:>15} {:>6}",
        "name",
        "u_deg",
        "conv",
        "residual",
        "v m/s",
        "step m",
        "T s",
        "|l|max",
        "over the radii",
        "without codec",
        "stable"
    );
    for c in &cycles {
        canid_host_sim::say!(
            "{:<6} {:>22} {:>5} {:>9.1e} {:>7.3} {:>7.3} {:>7.4} {:>8.3} {:>15} {:>15} {:>6}{}",
            c.name,
            format!("{:?}", c.u_deg),
            c.converged,
            c.residual,
            c.flight_velocity_mps,
            c.step_length_m,
            c.period_s,
            c.eigenvalue_abs.first().copied().unwrap_or(f64::NAN),
            c.eigenvalue_abs_interval
                .map(|[low, high]| format!("[{low:.3}, {high:.3}]"))
                .unwrap_or_else(|| "-".into()),
            c.without_codec
                .as_ref()
                .map(|w| format!("{:.3}", w.leading_eigenvalue_abs))
                .unwrap_or_else(|| "-".into()),
            c.stable,
            c.failure
                .as_deref()
                .map(|f| format!("  ({f})"))
                .unwrap_or_default()
        );
    }
    super::write_json(&out, &cycles)?;
    canid_host_sim::say!(
        "wrote {} in {:.1} s",
        out.display(),
        start.elapsed().as_secs_f64()
    );
    if !cycles[0].stable {
        return Err(MeshToolError::Unstable);
    }
    Ok(())
}
