//! `robustness`: Monte Carlo over robots unlike the model, each crossing
//! one small gap in both planning modes; writes robustness.json and
//! robustness.png.

use canid_firmware_host::workspace_file;
use canid_mesh_tables::figures::{success_panels, SuccessPanel};
use canid_mesh_tables::robustness::{
    binned, draws, failure_kind, run_draws, Distribution, DrawOutcome, SCALED_PARAMS,
};
use canid_mesh_tables::sweep::{Recovery, SweepPlanner, Verification};
use canid_mesh_tables::MeshToolError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Monte Carlo over robots unlike the model: each draw a plant (latency,
/// every mass, inertia, stiffness and damping, friction, sensor noise) and
/// a small gap, crossed by the unchanged firmware replanning and open
/// loop; writes robustness.json (every draw, its outcome and reason) and
/// robustness.png (success against each drawn value).
#[derive(clap::Args)]
pub struct RobustnessArgs {
    /// The plants: `realistic` (latency U[0, 2] ms, each parameter x U[0.9,
    /// 1.1], mu U[0.6, 1.0], datasheet sensor noise), `harsh` (U[0, 4] ms,
    /// x U[0.8, 1.2], mu U[0.5, 0.8], the noise doubled) or a TOML file
    /// over `realistic` (docs/robustness.md, "The Monte Carlo").
    #[arg(long, default_value = "realistic")]
    distribution: String,
    /// Draws (a plant and a gap each; two closed-loop runs).
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    draws: u32,
    /// Seed of the draws.
    #[arg(long, default_value_t = SEED)]
    seed: u64,
    /// Output directory [default: results/robustness/NAME, NAME the
    /// distribution's name or the file's stem].
    #[arg(long)]
    out: Option<PathBuf>,
    /// The mesh table the firmware plans with.
    #[arg(long, default_value_os_t = workspace_file("mesh-tables/tables/canid8.mesh"))]
    mesh: PathBuf,
    /// The limit-cycle file (the start apex).
    #[arg(long, default_value_os_t = workspace_file(canid_host_sim::cycles::DEFAULT_PATH))]
    limit_cycles: PathBuf,
}

/// The committed runs' seed.
pub const SEED: u64 = 20_261_222;

/// The files `robustness` writes.
const FILES: [&str; 2] = ["robustness.json", "robustness.png"];

/// One mode's counts.
#[derive(serde::Serialize)]
struct ModeSummary {
    crossed: usize,
    rate: f64,
    /// Failures by kind (numbers written `#`), most first.
    failures: Vec<(String, usize)>,
}

#[derive(serde::Serialize)]
struct Summary {
    distribution: Distribution,
    draws: usize,
    seed: u64,
    mesh: String,
    replan: ModeSummary,
    open_loop: ModeSummary,
    /// Draws that replanning crossed and open loop did not, and the other
    /// way round.
    replan_only: usize,
    open_loop_only: usize,
}

#[derive(serde::Serialize)]
struct RobustnessFile {
    summary: Summary,
    draws: Vec<DrawOutcome>,
}

/// The distribution `--distribution` names.
pub fn distribution(arg: &str) -> Result<Distribution, MeshToolError> {
    match arg {
        "realistic" => Ok(Distribution::realistic()),
        "harsh" => Ok(Distribution::harsh()),
        file => {
            let path = Path::new(file);
            let text = std::fs::read_to_string(path).map_err(|e| {
                MeshToolError::Distribution(format!(
                    "{file}: neither realistic, harsh nor a readable file ({e})"
                ))
            })?;
            let name = path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("file")
                .to_string();
            Distribution::from_toml(&name, &text)
                .map_err(|e| MeshToolError::Distribution(format!("{file}: {e}")))
        }
    }
}

fn mode_summary(
    outcomes: &[DrawOutcome],
    mode: impl Fn(&DrawOutcome) -> &Verification,
) -> ModeSummary {
    let crossed = outcomes.iter().filter(|o| mode(o).success).count();
    let mut failures = BTreeMap::new();
    for o in outcomes {
        if let Some(f) = &mode(o).failure {
            *failures.entry(failure_kind(f)).or_insert(0usize) += 1;
        }
    }
    let mut failures: Vec<(String, usize)> = failures.into_iter().collect();
    failures.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    ModeSummary {
        crossed,
        rate: crossed as f64 / outcomes.len().max(1) as f64,
        failures,
    }
}

/// Runs `robustness`.
pub fn run(args: RobustnessArgs) -> Result<(), MeshToolError> {
    let d = distribution(&args.distribution)?;
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("results/robustness").join(&d.name));
    super::check_output_dir(&out, &FILES)?;
    let table = canid_host_sim::files::load_table(&args.mesh)?;
    let start = canid_host_sim::cycles::load_fixed_point(&args.limit_cycles, "u1")?;
    let mut planner = SweepPlanner::new(
        false,
        Recovery::Policy,
        canid_firmware::capacity::PlannerCapacity::default(),
    );
    planner.firmware = d.firmware();
    let all = draws(&d, args.seed, args.draws as usize);
    // Each plant is checked before the work, so a bad file fails at once.
    for draw in &all {
        draw.plant.spec()?;
    }
    let t0 = std::time::Instant::now();
    let bar = super::progress_bar(0, "draws")?;
    let outcomes = run_draws(table, &start, &all, &planner, &bar)?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let replan = mode_summary(&outcomes, |o| &o.replan);
    let open_loop = mode_summary(&outcomes, |o| &o.open_loop);
    let summary = Summary {
        replan_only: outcomes
            .iter()
            .filter(|o| o.replan.success && !o.open_loop.success)
            .count(),
        open_loop_only: outcomes
            .iter()
            .filter(|o| !o.replan.success && o.open_loop.success)
            .count(),
        distribution: d.clone(),
        draws: outcomes.len(),
        seed: args.seed,
        mesh: args
            .mesh
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        replan,
        open_loop,
    };
    canid_host_sim::say!(
        "{} plants, {} draws (seed {}), the firmware told {} ms of loop delay, in {wall:.1} s: crossed replanning {} ({:.1}%), open loop {} ({:.1}%); replanning only {}, open loop only {}",
        d.name,
        summary.draws,
        summary.seed,
        d.firmware_latency_ms,
        summary.replan.crossed,
        100.0 * summary.replan.rate,
        summary.open_loop.crossed,
        100.0 * summary.open_loop.rate,
        summary.replan_only,
        summary.open_loop_only
    );
    for (mode, s) in [
        ("replanning", &summary.replan),
        ("open loop", &summary.open_loop),
    ] {
        for (kind, n) in &s.failures {
            canid_host_sim::say!("  {mode}: {n} x {kind}");
        }
    }
    let png = out.join("robustness.png");
    figure(&png, &d, &outcomes, &summary)?;
    let json = out.join("robustness.json");
    super::write_json(
        &json,
        &RobustnessFile {
            summary,
            draws: outcomes,
        },
    )?;
    canid_host_sim::say!("wrote {} and {}", json.display(), png.display());
    Ok(())
}

/// Success against latency, mu and each parameter's factor.
fn figure(
    path: &Path,
    d: &Distribution,
    outcomes: &[DrawOutcome],
    summary: &Summary,
) -> Result<(), MeshToolError> {
    const BINS: usize = 6;
    type Value = Box<dyn Fn(&DrawOutcome) -> f64>;
    let mut axes: Vec<(String, [f64; 2], Value)> = vec![(
        "sensor latency (ms)".into(),
        d.latency_ms,
        Box::new(|o: &DrawOutcome| o.draw.plant.latency_ms),
    )];
    if d.command_latency_ms[1] > d.command_latency_ms[0] {
        axes.push((
            "command latency (ms)".into(),
            d.command_latency_ms,
            Box::new(|o: &DrawOutcome| o.draw.plant.command_latency_ms),
        ));
    }
    if let Some(mu) = d.friction_mu {
        axes.push((
            "friction mu".into(),
            mu,
            Box::new(|o: &DrawOutcome| o.draw.plant.friction_mu.unwrap_or(f64::NAN)),
        ));
    }
    for (k, name) in SCALED_PARAMS.iter().enumerate() {
        axes.push((
            format!("{name} factor"),
            d.scale,
            Box::new(move |o: &DrawOutcome| o.draw.plant.scale[k].1),
        ));
    }
    axes.push((
        "gap width (m)".into(),
        d.w_gap,
        Box::new(|o: &DrawOutcome| o.draw.w_gap),
    ));
    let bins: Vec<_> = axes
        .iter()
        .map(|(_, range, value)| {
            (
                binned(outcomes, value, |o| o.replan.success, *range, BINS),
                binned(outcomes, value, |o| o.open_loop.success, *range, BINS),
            )
        })
        .collect();
    let panels: Vec<SuccessPanel> = axes
        .iter()
        .zip(&bins)
        .map(|((x_desc, range, _), (replan, open_loop))| SuccessPanel {
            x_desc,
            range: *range,
            replan,
            open_loop,
        })
        .collect();
    let title = format!(
        "{} plants, {} draws: crossed {:.1}% replanning, {:.1}% open loop",
        d.name,
        summary.draws,
        100.0 * summary.replan.rate,
        100.0 * summary.open_loop.rate
    );
    success_panels(path, &title, &panels, 5)
}
