//! `four-dof`: the 4-DOF model of paper Sec. III: its controllers
//! (Sec. III-B), the random sample the nominal bound was chosen from, its
//! mesh (Sec. III-C) and its gap sweep (Sec. III-D, Figs. 5 and 10).

use super::arguments::{
    parse_continuation_cm, parse_dthr, parse_grid_step, parse_max_nodes, parse_width_step,
};
use super::Bar;
use canid_firmware_host::workspace_file;
use canid_mesh_tables::four_dof::mesh::{mesh_four_dof, FourDofMap, DISTANCE_THRESHOLD};
use canid_mesh_tables::MeshToolError;
use std::path::{Path, PathBuf};

/// The commands of the 4-DOF model (each one's help is its arguments'
/// doc comment).
#[derive(clap::Subcommand)]
pub enum FourDofCommand {
    Controllers(ControllersArgs),
    NominalSample(NominalSampleArgs),
    Mesh(MeshArgs),
    Sweep(SweepArgs),
}

/// Runs a `four-dof` command.
pub fn run(command: FourDofCommand) -> Result<(), MeshToolError> {
    match command {
        FourDofCommand::Controllers(args) => controllers(args),
        FourDofCommand::NominalSample(args) => nominal_sample(args),
        FourDofCommand::Mesh(args) => mesh(args),
        FourDofCommand::Sweep(args) => sweep(args),
    }
}

/// The committed 4-DOF controllers, the default input of `mesh` and `sweep`.
const CONTROLLERS: &str = "results/4dof/controllers.json";

/// The step-length controllers of paper Sec. III-B: Newton-Raphson with
/// the Armijo rule (Alg. 3, Fig. 4) for nine desired step lengths 5 cm
/// apart around the nominal bound, and each controller's fixed point and
/// eigenvalues (docs/four-dof-model.md; the 8-DOF controllers are given:
/// see limit-cycle).
#[derive(clap::Args)]
pub struct ControllersArgs {
    /// Where to write the JSON.
    #[arg(long, default_value = CONTROLLERS)]
    out: PathBuf,
    /// Start every search from the nominal controller instead of from
    /// the one found for the neighbouring step length.
    #[arg(long)]
    from_nominal: bool,
    /// Take the next round's state as the found controller's fixed point
    /// (Newton) instead of the end of its step (the paper's Fig. 4).
    #[arg(long)]
    fixed_point_update: bool,
    /// Walk from one offset to the next through targets at most this
    /// far apart, cm (0.1 to 5; 5: straight from one offset to the next).
    #[arg(long, default_value_t = 5.0, value_parser = parse_continuation_cm)]
    continuation_cm: f64,
}

/// The random sample of 4-DOF controllers the nominal bound was chosen
/// from: each settles 40 steps, Newton finds its fixed point, and the
/// stable bounds with a true apex at 1-3 m/s are ranked by spectral radius.
#[derive(clap::Args)]
pub struct NominalSampleArgs {
    /// Where to write the JSON.
    #[arg(long, default_value = "results/4dof/nominal-sample.json")]
    out: PathBuf,
    /// How many (controller, apex) pairs to draw.
    #[arg(long, default_value_t = 60_000)]
    samples: usize,
    /// The generator's seed.
    #[arg(long, default_value_t = 11)]
    seed: u64,
}

/// The 4-DOF mesh of Sec. III-C: Alg. 1 from the controllers' fixed
/// points; writes its summary.
#[derive(clap::Args)]
pub struct MeshArgs {
    /// Distance threshold d_thr of eq. (1), in units of sigma (the
    /// paper's 5e-3 does not close, see the README).
    #[arg(long, default_value_t = DISTANCE_THRESHOLD, value_parser = parse_dthr)]
    dthr: f64,
    /// Stop with an error when the mesh grows past this many nodes.
    #[arg(long, default_value_t = MAX_NODES, value_parser = parse_max_nodes)]
    max_nodes: usize,
    /// The controllers (their fixed points seed the mesh).
    #[arg(long, default_value_os_t = workspace_file(CONTROLLERS))]
    controllers: PathBuf,
    /// Where to write the summary.
    #[arg(long, default_value = "results/4dof/mesh.json")]
    out: PathBuf,
}

/// The 4-DOF gap sweep (Fig. 5): remesh from the controllers, plan every
/// case of the grid with the eqs.-(10-13) A*, verify each plan; writes
/// sweep.json, fig5-feasibility.png and fig10-feasible-set.png.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Output directory.
    #[arg(long, default_value = "results/4dof")]
    out: PathBuf,
    /// The controllers.
    #[arg(long, default_value_os_t = workspace_file(CONTROLLERS))]
    controllers: PathBuf,
    /// The mesh's d_thr.
    #[arg(long, default_value_t = DISTANCE_THRESHOLD, value_parser = parse_dthr)]
    dthr: f64,
    /// The x_near step of the grid, m (0.01 to 0.7).
    #[arg(long, default_value_t = 0.05, value_parser = parse_grid_step)]
    step: f64,
    /// The w_gap step of the grid, m (0.01 to 0.1; widths up to 0.5 m).
    #[arg(long, default_value_t = 0.02, value_parser = parse_width_step)]
    width_step: f64,
    /// The 8-DOF sweep whose guaranteed width (replanning) Fig. 10 shows.
    #[arg(long, default_value_os_t = workspace_file("results/sweep/sweep.json"))]
    eight_dof_sweep: PathBuf,
}

/// The 4-DOF mesh's default node cap (see the README for why it is needed).
pub const MAX_NODES: usize = 30_000;

/// The figures and the JSON the sweep writes to its folder.
const SWEEP_FILES: [&str; 3] = [
    "fig5-feasibility.png",
    "fig10-feasible-set.png",
    "sweep.json",
];

/// `four-dof nominal-sample`.
fn nominal_sample(args: NominalSampleArgs) -> Result<(), MeshToolError> {
    use canid_mesh_tables::four_dof::sample::{sample_nominal, SampleBox};
    use canid_mesh_tables::four_dof::section::StepMap;
    let NominalSampleArgs { out, samples, seed } = args;
    super::check_output_file(&out)?;
    let start = std::time::Instant::now();
    let sample = sample_nominal(&StepMap::paper(), &SampleBox::default(), samples, seed, 40);
    canid_host_sim::say!(
        "{samples} samples: {} fixed points, {} stable, {} candidates (stable, true apex, 1-3 m/s)",
        sample.fixed_points,
        sample.stable,
        sample.candidates.len()
    );
    for c in sample.candidates.iter().take(5) {
        canid_host_sim::say!(
            "#{:<6} |l|max {:.3}  v {:.2} m/s  L {:.3} m  u=[{:.1}, {:.1}, {:.2}, {:.1}, {:.3}, {:.1}]",
            c.index,
            c.spectral_radius,
            c.forward_velocity_mps,
            c.step_length_m,
            c.u.rear_touchdown.to_degrees(),
            c.u.front_touchdown.to_degrees(),
            c.u.k1,
            c.u.k2,
            c.u.t_switch,
            c.u.delta_theta.to_degrees()
        );
    }
    super::write_json(&out, &sample)?;
    canid_host_sim::say!(
        "wrote {} in {:.1} s",
        out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `four-dof controllers`.
fn controllers(args: ControllersArgs) -> Result<(), MeshToolError> {
    use canid_mesh_tables::four_dof::nominal::{NOMINAL, NOMINAL_GUESS};
    use canid_mesh_tables::four_dof::search::{SearchSettings, StateUpdate};
    use canid_mesh_tables::four_dof::section::StepMap;
    use canid_mesh_tables::four_dof::study::{run_study, StudySettings, WarmStart};
    let ControllersArgs {
        out,
        from_nominal,
        fixed_point_update,
        continuation_cm,
    } = args;
    super::check_output_file(&out)?;
    let settings = StudySettings {
        warm_start: if from_nominal {
            WarmStart::Nominal
        } else {
            WarmStart::Neighbour
        },
        search: SearchSettings {
            state_update: if fixed_point_update {
                StateUpdate::FixedPoint
            } else {
                StateUpdate::StepEnd
            },
            ..SearchSettings::default()
        },
        continuation_step_cm: continuation_cm,
        ..StudySettings::default()
    };
    let start = std::time::Instant::now();
    let study = run_study(&StepMap::paper(), NOMINAL, &NOMINAL_GUESS, &settings)
        .map_err(MeshToolError::FourDof)?;
    let wall = start.elapsed().as_secs_f64();
    for line in canid_mesh_tables::four_dof::report::table(&study) {
        canid_host_sim::say!("{line}");
    }
    super::write_json(&out, &study)?;
    canid_host_sim::say!(
        "wrote {} in {wall:.1} s on {} threads",
        out.display(),
        rayon::current_num_threads().min(2)
    );
    Ok(())
}

/// `four-dof mesh`: Alg. 1 from the controllers' fixed points; writes
/// the summary JSON (no wall times in it, so it regenerates byte for byte).
fn mesh(args: MeshArgs) -> Result<(), MeshToolError> {
    let MeshArgs {
        dthr,
        max_nodes,
        controllers,
        out,
    } = args;
    super::check_output_file(&out)?;
    let map = FourDofMap::from_file(&controllers)?;
    let start = std::time::Instant::now();
    let bar = super::progress_bar(0, "steps")?;
    let (_, summary) = mesh_four_dof(&map, dthr, max_nodes, &Bar(bar.clone()))?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    canid_host_sim::say!(
        "4-DOF mesh, d_thr {dthr}: {} nodes (paper {}), seeds {:?}, {:.1}% of transitions fail, {} nodes with a successful transition, {} steps in {wall:.1} s on {} threads",
        summary.nodes,
        summary.paper_nodes,
        summary.seeded_by,
        100.0 * summary.failure_fraction,
        summary.nodes_with_a_successful_transition,
        summary.simulated_steps,
        rayon::current_num_threads()
    );
    super::write_json(&out, &summary)?;
    canid_host_sim::say!("wrote {}", out.display());
    Ok(())
}

/// The paper's 4-DOF guarantee (Sec. V): any gap up to 0.18 m for a
/// lookahead of 0-0.5 m (nothing stated beyond).
const PAPER_FOUR_DOF: [(f64, f64); 2] = [(0.0, 0.18), (0.5, 0.18)];

/// The largest gap width of the 4-DOF grid, m.
pub const MAX_WIDTH: f64 = 0.5;

#[derive(serde::Serialize)]
struct Summary {
    planner: &'static str,
    distance_threshold: f64,
    mesh_nodes: usize,
    goal_nodes: usize,
    x_near_step_m: f64,
    w_gap_step_m: f64,
    w_gap_max_m: f64,
    steps_after_plan: usize,
    cases: usize,
    planned: usize,
    crossed: usize,
    failed_in_simulation: usize,
    mean_plan_length: f64,
    guaranteed_width: Vec<(f64, f64)>,
    guaranteed_width_within_window: Vec<(f64, f64)>,
    window_m: f64,
    paper_guaranteed_width: Vec<(f64, f64)>,
}

/// The lookahead window of the paper's statement of the 4-DOF guarantee
/// ("for a lookahead between zero and half a meter", Sec. V), m.
const WINDOW: f64 = 0.5;

/// For each lookahead L, the largest width w such that every case with
/// x_near in [L, L + WINDOW) and w_gap <= w crossed: the paper's 0.18 m is
/// this at L = 0. (Fig. 10's line asks it of every x_near >= L.)
fn windowed_width(
    cases: &[canid_mesh_tables::sweep::SweepCase],
    ok: impl Fn(&canid_mesh_tables::sweep::SweepCase) -> bool + Copy,
) -> Vec<(f64, f64)> {
    let mut xs: Vec<f64> = cases.iter().map(|c| c.x_near).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    xs.iter()
        .map(|&l| {
            let window: Vec<_> = cases
                .iter()
                .filter(|c| c.x_near >= l && c.x_near < l + WINDOW - 1e-9)
                .cloned()
                .collect();
            let w = canid_mesh_tables::sweep::guaranteed_width(&window, ok)
                .first()
                .map_or(0.0, |p| p.1);
            (l, w)
        })
        .collect()
}

/// The 8-DOF guaranteed width (replanning) of a committed sweep.json.
fn eight_dof_line(path: &Path) -> Result<Vec<(f64, f64)>, MeshToolError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| MeshToolError::FourDof(format!("{}: {e}", path.display())))?;
    let json: serde_json::Value = serde_json::from_str(&text)?;
    let line = json
        .pointer("/summary/guaranteed_width_replan")
        .and_then(serde_json::Value::as_array)
        .ok_or_else(|| {
            MeshToolError::FourDof(format!(
                "{}: no summary.guaranteed_width_replan",
                path.display()
            ))
        })?;
    Ok(line
        .iter()
        .filter_map(|p| Some((p.get(0)?.as_f64()?, p.get(1)?.as_f64()?)))
        .collect())
}

/// `four-dof sweep`: remesh, plan every case of the Fig. 5 grid with the
/// eqs.-(10-13) A*, verify each plan; writes sweep.json (no wall times: it
/// regenerates byte for byte), Fig. 5 and Fig. 10.
fn sweep(args: SweepArgs) -> Result<(), MeshToolError> {
    use canid_mesh_tables::figures::{feasibility_map, feasible_set_plot};
    use canid_mesh_tables::four_dof::sweep::{
        grid, run_sweep_with_progress, FourDofGraph, STEPS_AFTER_PLAN,
    };
    use canid_mesh_tables::sweep::guaranteed_width;
    use plotters::style::RGBColor;
    super::check_output_dir(&args.out, &SWEEP_FILES)?;
    let eight = eight_dof_line(&args.eight_dof_sweep)?;
    let map = FourDofMap::from_file(&args.controllers)?;
    let t0 = std::time::Instant::now();
    let bar = super::progress_bar(0, "steps")?;
    let (mesh, _) = mesh_four_dof(&map, args.dthr, MAX_NODES, &Bar(bar.clone()))?;
    bar.finish_and_clear();
    let meshed = t0.elapsed().as_secs_f64();
    let graph = FourDofGraph::new(mesh, map.nominal_index()?);
    let config = canid_firmware::PlannerConfig::four_dof();
    let cases = grid(args.step, args.width_step, MAX_WIDTH);
    let bar = super::progress_bar(0, "cases")?;
    let results = run_sweep_with_progress(&map, &graph, &config, &cases, &bar)?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64() - meshed;
    let ok =
        |c: &canid_mesh_tables::sweep::SweepCase| c.open_loop.as_ref().is_some_and(|v| v.success);
    let planned: Vec<_> = results.iter().filter(|c| c.planned).collect();
    let crossed = results.iter().filter(|c| ok(c)).count();
    let astar_max = results.iter().map(|c| c.astar_s).fold(0.0, f64::max);
    let astar_mean = results.iter().map(|c| c.astar_s).sum::<f64>() / results.len().max(1) as f64;
    let summary = Summary {
        planner: "eqs. 10-13, goal: both toes across",
        distance_threshold: args.dthr,
        mesh_nodes: graph.mesh().nodes.len(),
        goal_nodes: graph.goal_count(),
        x_near_step_m: args.step,
        w_gap_step_m: args.width_step,
        w_gap_max_m: MAX_WIDTH,
        steps_after_plan: STEPS_AFTER_PLAN,
        cases: results.len(),
        planned: planned.len(),
        crossed,
        failed_in_simulation: planned.len() - crossed,
        mean_plan_length: planned.iter().map(|c| c.plan_length as f64).sum::<f64>()
            / planned.len().max(1) as f64,
        guaranteed_width: guaranteed_width(&results, ok),
        guaranteed_width_within_window: windowed_width(&results, ok),
        window_m: WINDOW,
        paper_guaranteed_width: PAPER_FOUR_DOF.to_vec(),
    };
    canid_host_sim::say!(
        "4-DOF sweep: mesh {} nodes ({} goals) in {meshed:.1} s; {} cases in {wall:.1} s: {} planned (mean {:.1} steps), {} crossed in simulation, {} plans failed",
        summary.mesh_nodes, summary.goal_nodes, summary.cases, summary.planned, summary.mean_plan_length, crossed, summary.failed_in_simulation
    );
    canid_host_sim::say!(
        "A* mean {:.2} ms, max {:.2} ms (wall, not a benchmark; not in the JSON)",
        astar_mean * 1e3,
        astar_max * 1e3
    );
    let at = |l: f64| {
        summary
            .guaranteed_width
            .iter()
            .find(|p| p.0 >= l - 1e-9)
            .map_or(0.0, |p| p.1)
    };
    let within = |l: f64| {
        summary
            .guaranteed_width_within_window
            .iter()
            .find(|p| p.0 >= l - 1e-9)
            .map_or(0.0, |p| p.1)
    };
    for l in [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5] {
        canid_host_sim::say!(
            "guaranteed width from lookahead {l:.2} m: {:.2} m (all x_near >= {l:.2}); {:.2} m (x_near in [{l:.2}, {:.2}))",
            at(l),
            within(l),
            l + WINDOW
        );
    }
    let four_dof_lines = [
        (
            "4-DOF, ours: every x_near >= the lookahead",
            summary.guaranteed_width.as_slice(),
            RGBColor(210, 30, 30),
            true,
        ),
        (
            "4-DOF, ours: x_near within 0.5 m of the lookahead",
            summary.guaranteed_width_within_window.as_slice(),
            RGBColor(240, 140, 40),
            true,
        ),
        (
            "paper, 4-DOF (0.18 m to 0.5 m)",
            PAPER_FOUR_DOF.as_slice(),
            RGBColor(240, 150, 150),
            true,
        ),
    ];
    feasibility_map(
        &args.out.join("fig5-feasibility.png"),
        "4-DOF: A* plans (eqs. 10-13) run open loop",
        &results,
        |c| c.open_loop.as_ref(),
        &four_dof_lines,
    )?;
    let feasible: Vec<(f64, f64)> = results
        .iter()
        .filter(|c| ok(c))
        .map(|c| (c.x_near, c.w_gap))
        .collect();
    feasible_set_plot(
        &args.out.join("fig10-feasible-set.png"),
        &feasible,
        &[
            four_dof_lines[0],
            four_dof_lines[1],
            (
                "8-DOF, ours (replanning, results/sweep)",
                &eight,
                RGBColor(0, 0, 0),
                false,
            ),
            four_dof_lines[2],
            (
                "paper, 8-DOF (0.04 m to 0.5 m, then 0.375 m)",
                &super::sweep::PAPER_GUARANTEED_WIDTH,
                RGBColor(150, 150, 150),
                false,
            ),
        ],
    )?;
    // Every case without its wall time (and without the replanning field
    // the 4-DOF sweep has no use for), so the file regenerates exactly.
    let cases: Vec<serde_json::Value> = results
        .iter()
        .map(|c| {
            let mut v = serde_json::to_value(c)?;
            if let Some(o) = v.as_object_mut() {
                o.remove("astar_s");
                o.remove("replan");
            }
            Ok(v)
        })
        .collect::<Result<_, serde_json::Error>>()?;
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "summary": summary,
        "cases": cases,
    }))?;
    super::write(&args.out.join("sweep.json"), json + "\n")?;
    canid_host_sim::say!(
        "wrote {}/sweep.json, fig5-feasibility.png, fig10-feasible-set.png",
        args.out.display()
    );
    Ok(())
}
