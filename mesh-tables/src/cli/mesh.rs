//! `mesh`: the 8-DOF table (paper Alg. 1, Sec. IV).

use super::arguments::{
    parse_controller_set, parse_dthr, parse_effort, parse_max_nodes, parse_samples,
};
use super::{controller_names, feedback_firmware, Bar, FEEDBACK_LIMIT_DEG};
use canid_firmware::FirmwareConfig;
use canid_firmware_host::workspace_file;
use canid_mesh_tables::MeshToolError;
use canid_plant::{Model, SimConfig};
use canid_shared::{ControllerSet, ModelParams};
use std::path::PathBuf;

/// Mesh the reachable apex states (paper Alg. 1) and write the compact
/// table the planner and the firmware read (the 4-DOF mesh: `four-dof
/// mesh`).
#[derive(clap::Args)]
pub struct MeshArgs {
    /// Distance threshold d_thr of eq. (1), in units of sigma (default 2.2
    /// for the extended controllers, 2 for the paper's: the paper's 0.5
    /// makes a mesh too large for us, and at 2.2 the extended table fits
    /// the 512 KiB table budget, see the README).
    #[arg(long, value_parser = parse_dthr)]
    dthr: Option<f64>,
    /// Stop with an error when the mesh grows past this many nodes.
    #[arg(long, default_value_t = 65_000, value_parser = parse_max_nodes)]
    max_nodes: usize,
    /// Starts each transition is simulated from (the node's own state
    /// and states in its cell), for the table's risk and spreads.
    #[arg(long, default_value_t = canid_mesh_tables::mesh::samples::SAMPLES, value_parser = parse_samples)]
    samples: usize,
    /// Where to write the table [default: mesh-tables/tables/canid8.mesh,
    /// with --controller-set paper canid8-paper.mesh].
    #[arg(long)]
    out: Option<PathBuf>,
    /// The limit-cycle file whose u1 fixed point seeds the mesh.
    #[arg(long, default_value_os_t = workspace_file(canid_host_sim::cycles::DEFAULT_PATH))]
    limit_cycles: PathBuf,
    /// The controllers to mesh over: `paper` (the seven of Sec. IV-D) or
    /// `extended` (those and fl+10).
    #[arg(long, default_value = "extended", value_parser = parse_controller_set)]
    controller_set: ControllerSet,
    /// An experiment: mesh under the step-to-step apex feedback designed
    /// with this effort weight (as `basin --feedback --effort`). The table
    /// does not hold the gain: sweep it with the same --feedback-effort.
    /// Needs --out (the committed tables are the plain firmware's).
    #[arg(long, value_parser = parse_effort, requires = "out")]
    feedback_effort: Option<f64>,
    /// A robust table (beyond the paper): each transition's sampled starts
    /// are stepped on robots drawn from this distribution (`realistic`,
    /// `harsh` or a file, as `robustness --distribution`), with the
    /// firmware told its loop delay, so the table's risk and spreads cover
    /// them. The nodes, their nominal transitions and the goals stay
    /// nominal. Needs --out.
    #[arg(
        long,
        value_name = "DISTRIBUTION",
        requires = "out",
        conflicts_with = "feedback_effort"
    )]
    robust: Option<String>,
}

/// Plants a robust table's samples are drawn from, cycled over the
/// samples of every transition.
const ROBUST_PLANTS: usize = 64;

/// The mesh's default d_thr for a controller set: 2 for the paper's seven;
/// 2.2 for the extended set, whose table at 2 (4330 nodes, 672 KiB) is
/// beyond the 512 KiB table budget (2758 nodes, 428 KiB at 2.2).
fn default_dthr(set: ControllerSet) -> f64 {
    match set {
        ControllerSet::Paper => 2.0,
        ControllerSet::Extended => 2.2,
    }
}

/// The committed table of a controller set (the board and the emulated
/// replay include `canid8.mesh`).
fn default_table(set: ControllerSet) -> &'static str {
    match set {
        ControllerSet::Paper => "mesh-tables/tables/canid8-paper.mesh",
        ControllerSet::Extended => "mesh-tables/tables/canid8.mesh",
    }
}

/// Runs `mesh`: writes the table and reports it.
pub fn run(args: MeshArgs) -> Result<(), MeshToolError> {
    use canid_mesh_tables::mesh::canid8::{reachable_scaling, table_contents, StepContext};
    use canid_mesh_tables::mesh::generate;
    use canid_mesh_tables::mesh::samples::{sample_transitions, verify_goals, GOAL_CHECK};
    let MeshArgs {
        dthr,
        max_nodes,
        samples,
        out,
        limit_cycles,
        controller_set: controllers,
        feedback_effort,
        robust,
    } = args;
    let dthr = dthr.unwrap_or(default_dthr(controllers));
    let out = out.unwrap_or_else(|| default_table(controllers).into());
    super::check_output_file(&out)?;
    let seed = canid_host_sim::cycles::load_fixed_point(&limit_cycles, "u1")?;
    let firmware = match feedback_effort {
        Some(effort) => feedback_firmware(&seed, effort, FEEDBACK_LIMIT_DEG)?.0,
        None => FirmwareConfig::default(),
    };
    let mut ctx = StepContext::new(
        Model::new(ModelParams::CANID),
        SimConfig::default(),
        firmware,
        controllers,
    );
    if let Some(name) = &robust {
        let d = super::robustness::distribution(name)?;
        ctx.sample_plants =
            canid_mesh_tables::robustness::draws(&d, super::robustness::SEED, ROBUST_PLANTS)
                .iter()
                .map(|draw| {
                    let spec = draw.plant.spec()?;
                    Ok(canid_mesh_tables::mesh::canid8::SamplePlant {
                        model: Model::new(spec.params),
                        config: spec.sim_config(),
                        effects: spec.effects,
                        firmware: d.firmware(),
                    })
                })
                .collect::<Result<_, MeshToolError>>()?;
        canid_host_sim::say!(
            "robust table: samples stepped on {ROBUST_PLANTS} {} plants (seed {}), the firmware told {} ms",
            d.name,
            super::robustness::SEED,
            d.firmware_latency_ms
        );
    }
    let start = std::time::Instant::now();
    let (mean, sigma) = reachable_scaling(&ctx, &seed);
    let scaling_s = start.elapsed().as_secs_f64();
    let bar = super::progress_bar(7, "steps")?;
    let seed = seed.to_vector();
    let mut mesh = generate(
        &ctx,
        &seed,
        dthr,
        mean,
        sigma,
        max_nodes,
        samples.saturating_sub(1),
        &Bar(bar.clone()),
    )?;
    bar.finish_and_clear();
    let meshed_s = start.elapsed().as_secs_f64();
    let meshed_steps = mesh.simulated_steps;
    let across = sample_transitions(&ctx, &mut mesh, samples)?;
    let sampled_s = start.elapsed().as_secs_f64();
    let (candidates, goals) = verify_goals(&ctx, &mut mesh, samples, &GOAL_CHECK)?;
    if !mesh.goal[0] {
        return Err(MeshToolError::LimitCycleNotAGoal);
    }
    let wall = start.elapsed().as_secs_f64();
    let bytes = canid_shared::mesh_table::encode(&table_contents(&mesh, GOAL_CHECK.steps))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        super::create_dir_all(dir)?;
    }
    super::write(&out, &bytes)?;
    canid_host_sim::say!(
        "controllers: {} ({})",
        controllers.name(),
        controller_names(controllers)
    );
    canid_host_sim::say!(
        "d_thr {dthr}: {} nodes, {} transitions, {:.1}% fail ({meshed_steps} steps)",
        mesh.nodes.len(),
        mesh.transitions.len(),
        100.0 * mesh.failure_fraction()
    );
    let mut by_code = std::collections::BTreeMap::new();
    for t in &mesh.transitions {
        if let canid_shared::mesh_table::Successor::Failed(code) = t.successor {
            *by_code.entry(format!("{code:?}")).or_insert(0usize) += 1;
        }
    }
    canid_host_sim::say!(
        "failed transitions by cause: {}",
        by_code
            .iter()
            .map(|(code, n)| format!("{code} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let risky = mesh
        .transitions
        .iter()
        .filter(|t| {
            matches!(t.successor, canid_shared::mesh_table::Successor::Node(_))
                && t.failed_samples > 0
        })
        .count();
    let mut spreads: Vec<f32> = mesh
        .transitions
        .iter()
        .filter(|t| matches!(t.successor, canid_shared::mesh_table::Successor::Node(_)))
        .flat_map(|t| [t.rear_spread, t.front_spread])
        .collect();
    spreads.sort_by(f32::total_cmp);
    let percentile = |p: f64| {
        spreads
            .get(((spreads.len().max(1) - 1) as f64 * p) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    canid_host_sim::say!(
        "samples: {samples} starts per transition; {risky} of the successful transitions failed from some start; foothold spread p50 {:.1} mm, p90 {:.1} mm, max {:.1} mm; {across} sampled touchdowns on the other side of the step's end apex from the nominal",
        percentile(0.5) * 1e3,
        percentile(0.9) * 1e3,
        percentile(1.0) * 1e3
    );
    canid_host_sim::say!(
        "goals: {goals} of {candidates} nodes within {} d_thr of the limit cycle keep bounding {} u1 steps from all their starts, the last {} within {} d_thr of it",
        GOAL_CHECK.radius,
        GOAL_CHECK.steps,
        GOAL_CHECK.back_steps,
        GOAL_CHECK.back_radius
    );
    canid_host_sim::say!("mean hip advance mu_dx {:.4} m", mesh.mean_hip_advance());
    canid_host_sim::say!(
        "wall time {wall:.1} s on {} threads: {scaling_s:.1} s random walks for sigma, {:.1} s meshing, {:.1} s samples, {:.1} s goals; {} steps simulated",
        rayon::current_num_threads(),
        meshed_s - scaling_s,
        sampled_s - meshed_s,
        wall - sampled_s,
        mesh.simulated_steps
    );
    canid_host_sim::say!(
        "table {} bytes ({:.1} KiB) -> {}",
        bytes.len(),
        bytes.len() as f64 / 1024.0,
        out.display()
    );
    let own = mesh.own_sigma();
    canid_host_sim::say!("{:<8} {:>12} {:>12}", "", "sigma walks", "sigma mesh");
    for (k, name) in canid_plant::ApexState::NAMES.iter().enumerate() {
        canid_host_sim::say!("{name:<8} {:>12.4e} {:>12.4e}", mesh.sigma[k], own[k]);
    }
    Ok(())
}
