//! `sweep`: the 8-DOF gap feasibility sweep (paper Figs. 9, 10), or the
//! animation of some of its cases.

use super::arguments::{parse_effort, parse_grid_step};
use super::{controller_names, feedback_firmware, FEEDBACK_LIMIT_DEG};
use canid_firmware_host::workspace_file;
use canid_mesh_tables::sweep::{Recovery, SweepCase, SweepPlanner, Verification};
use canid_mesh_tables::MeshToolError;
use std::path::{Path, PathBuf};

/// The gap feasibility sweep (paper Fig. 9): plan, then verify in closed
/// loop open loop and replanning; writes sweep.json and the figures (the
/// 4-DOF sweep: `four-dof sweep`).
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Output directory.
    #[arg(long, default_value = "results/sweep")]
    out: PathBuf,
    /// The mesh table.
    #[arg(long, default_value_os_t = workspace_file("mesh-tables/tables/canid8.mesh"))]
    mesh: PathBuf,
    /// Grid step, m (0.01 to 0.7).
    #[arg(long, default_value_t = 0.05, value_parser = parse_grid_step)]
    step: f64,
    /// The limit-cycle file (the start apex).
    #[arg(long, default_value_os_t = workspace_file(canid_host_sim::cycles::DEFAULT_PATH))]
    limit_cycles: PathBuf,
    /// In which modes the runs steer back to a goal through the mesh
    /// once the gap is behind (`policy`: as the planner's policy has
    /// it: the default one steers back in both modes once the plan has
    /// run out, the paper's planner, `--paper-planner`, in replanning
    /// only, at every apex; `open-loop`: the default's rule before
    /// replanning steered back too).
    #[arg(long, value_enum, default_value_t = Recovery::Policy)]
    recovery: Recovery,
    /// The same as `--recovery none`: no steering back in either mode.
    #[arg(long, conflicts_with = "recovery")]
    no_recovery: bool,
    /// Plan with the paper's A* (eqs. 29-30 on the nominal transitions,
    /// the goal near the limit cycle) instead of the risk-aware planner.
    #[arg(long)]
    paper_planner: bool,
    /// Instead of the grid, this many random single-gap cases (w_gap
    /// 0.03-0.30 m, x_near 0.5-2.2 m) and a third as many two-gap
    /// cases, from --seed; writes offgrid.json (no figures).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    off_grid: Option<u32>,
    /// Seed of the off-grid cases.
    #[arg(long, default_value_t = canid_mesh_tables::sweep::OFF_GRID_SEED)]
    seed: u64,
    /// The planner's search memory, nodes (256 .. 16384, a power of
    /// two): 16384 as the host firmware, 2048 as the board's.
    #[arg(long, default_value = "16384", value_parser = canid_firmware_host::arguments::parse_planner_nodes)]
    planner_nodes: canid_firmware::capacity::PlannerCapacity,
    /// An experiment: run the firmware under the step-to-step apex
    /// feedback designed with this effort weight (for a table made with
    /// `mesh --feedback-effort` and the same weight). Needs --out and
    /// --mesh (the committed sweeps are the plain firmware's).
    #[arg(long, value_parser = parse_effort, conflicts_with = "animate", requires_all = ["out", "mesh"])]
    feedback_effort: Option<f64>,
    /// Instead of the grid, run only this case (repeatable) and write
    /// the animation of each of its runs, as bound's bound.gif, to
    /// --animation-dir: gap-X_NEAR-WIDTH-open-loop.gif (when A*
    /// planned) and gap-X_NEAR-WIDTH-replan.gif.
    #[arg(long, value_name = "X_NEAR:WIDTH", value_parser = canid_host_sim::arguments::parse_gap)]
    animate: Vec<(f64, f64)>,
    /// Where --animate writes.
    #[arg(long, default_value = "runs/sweep", requires = "animate")]
    animation_dir: PathBuf,
    /// Playback speed of --animate's GIFs: 1 is real time (0.01 to 100).
    #[arg(
        long,
        default_value_t = 1.0,
        value_parser = canid_host_sim::animation::parse_speed,
        allow_hyphen_values = true,
        requires = "animate"
    )]
    animation_speed: f64,
}

/// The paper's guaranteed width for the 8-DOF maneuvers (Fig. 10's black
/// line as its text states it): about 0.04 m for a lookahead of 0-0.5 m,
/// 0.375 m beyond.
pub const PAPER_GUARANTEED_WIDTH: [(f64, f64); 3] = [(0.0, 0.04), (0.5, 0.375), (2.8, 0.375)];

/// The figures and the JSON a grid sweep writes to its folder.
const GRID_FILES: [&str; 4] = [
    "fig9-open-loop.png",
    "fig9-replan.png",
    "fig10-guaranteed-width.png",
    "sweep.json",
];

#[derive(serde::Serialize)]
struct SweepSummary {
    /// "risk-aware" or "paper".
    planner: &'static str,
    /// The mesh's controllers: "paper" or "extended".
    controllers: &'static str,
    planner_nodes: usize,
    /// The apex feedback's effort weight, when the runs were under it.
    #[serde(skip_serializing_if = "Option::is_none")]
    feedback_effort: Option<f64>,
    cases: usize,
    planned: usize,
    open_loop_success: usize,
    replan_success: usize,
    /// Runs that fell once the rear hip had passed the last far edge.
    open_loop_falls_after_gap: usize,
    replan_falls_after_gap: usize,
    /// Crossed runs whose last apexes were not back at the limit cycle
    /// (u1's irregular regime: `Verification::back_on_limit_cycle`).
    open_loop_crossed_off_limit_cycle: usize,
    replan_crossed_off_limit_cycle: usize,
    mean_plan_length: f64,
    astar_mean_s: f64,
    astar_max_s: f64,
    guaranteed_width_open_loop: Vec<(f64, f64)>,
    guaranteed_width_replan: Vec<(f64, f64)>,
}

#[derive(serde::Serialize)]
struct SweepFile {
    summary: SweepSummary,
    cases: Vec<SweepCase>,
}

/// Runs `sweep`: the grid (or the off-grid set) and its report, or with
/// `--animate` the animations of the cases given.
pub fn run(args: SweepArgs) -> Result<(), MeshToolError> {
    let planner = SweepPlanner::new(
        args.paper_planner,
        if args.no_recovery {
            Recovery::None
        } else {
            args.recovery
        },
        args.planner_nodes,
    );
    if !args.animate.is_empty() {
        return canid_mesh_tables::watch::animate_cases(
            &args.animate,
            &args.mesh,
            &args.limit_cycles,
            &planner,
            &args.animation_dir,
            args.animation_speed,
        );
    }
    sweep(
        args.out,
        args.mesh,
        args.step,
        args.limit_cycles,
        planner,
        args.off_grid.map(|n| (n as usize, args.seed)),
        args.feedback_effort,
    )
}

fn sweep(
    out: PathBuf,
    mesh: PathBuf,
    step: f64,
    limit_cycles: PathBuf,
    mut planner: SweepPlanner,
    off_grid: Option<(usize, u64)>,
    feedback_effort: Option<f64>,
) -> Result<(), MeshToolError> {
    let paper_planner = planner.policy.config == canid_firmware::PlannerConfig::paper();
    use canid_mesh_tables::figures::{feasibility_map, guaranteed_width_plot};
    use canid_mesh_tables::sweep::{grid, guaranteed_width, run_sweep_with_progress};
    match off_grid {
        Some(_) => super::check_output_dir(&out, &["offgrid.json"])?,
        None => super::check_output_dir(&out, &GRID_FILES)?,
    }
    let table = canid_host_sim::files::load_table(&mesh)?;
    let controllers = table.controller_set().name();
    let start = canid_host_sim::cycles::load_fixed_point(&limit_cycles, "u1")?;
    if let Some(effort) = feedback_effort {
        planner.firmware = feedback_firmware(&start, effort, FEEDBACK_LIMIT_DEG)?.0;
    }
    let cases = match off_grid {
        Some((n, seed)) => canid_mesh_tables::sweep::off_grid(seed, n, n / 3),
        None => grid(step),
    };
    let t0 = std::time::Instant::now();
    let bar = super::progress_bar(0, "cases")?;
    let results = run_sweep_with_progress(table, &start, &cases, &planner, &bar);
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let planned: Vec<_> = results.iter().filter(|c| c.planned).collect();
    let ok = |v: &Option<Verification>| v.as_ref().is_some_and(|v| v.success);
    let after = |v: &Option<Verification>| v.as_ref().and_then(|v| v.fell_after_gap) == Some(true);
    let off =
        |v: &Option<Verification>| v.as_ref().and_then(|v| v.back_on_limit_cycle) == Some(false);
    let summary = SweepSummary {
        planner: if paper_planner { "paper" } else { "risk-aware" },
        controllers,
        planner_nodes: planner.capacity.nodes(),
        feedback_effort,
        cases: results.len(),
        planned: planned.len(),
        open_loop_success: results.iter().filter(|c| ok(&c.open_loop)).count(),
        replan_success: results.iter().filter(|c| ok(&c.replan)).count(),
        open_loop_falls_after_gap: results.iter().filter(|c| after(&c.open_loop)).count(),
        replan_falls_after_gap: results.iter().filter(|c| after(&c.replan)).count(),
        open_loop_crossed_off_limit_cycle: results.iter().filter(|c| off(&c.open_loop)).count(),
        replan_crossed_off_limit_cycle: results.iter().filter(|c| off(&c.replan)).count(),
        mean_plan_length: planned.iter().map(|c| c.plan_length as f64).sum::<f64>()
            / planned.len().max(1) as f64,
        astar_mean_s: results.iter().map(|c| c.astar_s).sum::<f64>() / results.len().max(1) as f64,
        astar_max_s: results.iter().map(|c| c.astar_s).fold(0.0, f64::max),
        guaranteed_width_open_loop: guaranteed_width(&results, |c| ok(&c.open_loop)),
        guaranteed_width_replan: guaranteed_width(&results, |c| ok(&c.replan)),
    };
    canid_host_sim::say!(
        "{} planner, {controllers} controllers ({}): {} table nodes",
        summary.planner,
        controller_names(table.controller_set()),
        table.node_count()
    );
    canid_host_sim::say!(
        "{} cases in {wall:.1} s: {} planned (mean {:.1} steps), crossed open loop {}, with replanning {}",
        summary.cases, summary.planned, summary.mean_plan_length, summary.open_loop_success, summary.replan_success
    );
    canid_host_sim::say!(
        "runs that fell once past the last far edge: open loop {}, replanning {}",
        summary.open_loop_falls_after_gap,
        summary.replan_falls_after_gap
    );
    canid_host_sim::say!(
        "crossed runs not back at the limit cycle at their end: open loop {}, replanning {}",
        summary.open_loop_crossed_off_limit_cycle,
        summary.replan_crossed_off_limit_cycle
    );
    canid_host_sim::say!(
        "A* mean {:.2} ms, max {:.2} ms (wall, not a benchmark)",
        summary.astar_mean_s * 1e3,
        summary.astar_max_s * 1e3
    );
    let at = |line: &[(f64, f64)], l: f64| {
        line.iter()
            .find(|p| p.0 >= l - 1e-9)
            .map(|p| p.1)
            .unwrap_or(0.0)
    };
    if let Some((n, seed)) = off_grid {
        return write_off_grid(&out, seed, n, summary, results);
    }
    for l in [0.0, 0.5, 1.0, 1.5, 2.0, 2.5] {
        canid_host_sim::say!(
            "guaranteed width from lookahead {l:.1} m: open loop {:.2} m, replanning {:.2} m",
            at(&summary.guaranteed_width_open_loop, l),
            at(&summary.guaranteed_width_replan, l)
        );
    }
    let paper_line = (
        "paper, 8-DOF: reliably crossed (0.04 m to 0.5 m, then 0.375 m)",
        PAPER_GUARANTEED_WIDTH.as_slice(),
        plotters::style::RGBColor(150, 150, 150),
        true,
    );
    feasibility_map(
        &out.join("fig9-open-loop.png"),
        "A* plans run open loop (the paper's way)",
        &results,
        |c| c.open_loop.as_ref(),
        &[
            (
                "ours: guaranteed crossed (every x_near >= the lookahead)",
                &summary.guaranteed_width_open_loop,
                plotters::style::RGBColor(0, 0, 0),
                false,
            ),
            paper_line,
        ],
    )?;
    feasibility_map(
        &out.join("fig9-replan.png"),
        "Replanning at the apexes",
        &results,
        |c| c.replan.as_ref(),
        &[
            (
                "ours: guaranteed crossed (every x_near >= the lookahead)",
                &summary.guaranteed_width_replan,
                plotters::style::RGBColor(0, 0, 0),
                false,
            ),
            paper_line,
        ],
    )?;
    guaranteed_width_plot(
        &out.join("fig10-guaranteed-width.png"),
        &[
            (
                "open loop",
                &summary.guaranteed_width_open_loop,
                plotters::style::RGBColor(0, 0, 0),
            ),
            (
                "replanning",
                &summary.guaranteed_width_replan,
                plotters::style::RGBColor(200, 30, 30),
            ),
            (
                "paper, 8-DOF (0.04 m to 0.5 m, then 0.375 m)",
                &PAPER_GUARANTEED_WIDTH,
                plotters::style::RGBColor(150, 150, 150),
            ),
        ],
    )?;
    // A* times are wall-clock and vary run to run; everything else is deterministic.
    let file = SweepFile {
        summary,
        cases: results,
    };
    let json = serde_json::to_string_pretty(&file)?;
    super::write(&out.join("sweep.json"), json + "\n")?;
    canid_host_sim::say!("wrote {}/sweep.json and three figures", out.display());
    Ok(())
}

/// Reports and writes an off-grid sweep (`offgrid.json`).
fn write_off_grid(
    out: &Path,
    seed: u64,
    singles: usize,
    summary: SweepSummary,
    results: Vec<SweepCase>,
) -> Result<(), MeshToolError> {
    let ok = |v: &Option<Verification>| v.as_ref().is_some_and(|v| v.success);
    let (one, two) = results.split_at(singles.min(results.len()));
    for (name, part) in [("one gap", one), ("two gaps", two)] {
        let narrowest = part
            .iter()
            .filter(|c| !ok(&c.replan))
            .map(|c| c.second_gap.map_or(c.w_gap, |g| c.w_gap.min(g[1])))
            .fold(f64::INFINITY, f64::min);
        canid_host_sim::say!(
            "{name}: {} cases, crossed open loop {}, with replanning {}; narrowest gap of a case replanning did not cross: {}",
            part.len(),
            part.iter().filter(|c| ok(&c.open_loop)).count(),
            part.iter().filter(|c| ok(&c.replan)).count(),
            if narrowest.is_finite() { format!("{narrowest:.3} m") } else { "none".into() }
        );
    }
    #[derive(serde::Serialize)]
    struct OffGridFile {
        seed: u64,
        summary: SweepSummary,
        cases: Vec<SweepCase>,
    }
    let json = serde_json::to_string_pretty(&OffGridFile {
        seed,
        summary,
        cases: results,
    })?;
    super::write(&out.join("offgrid.json"), json + "\n")?;
    canid_host_sim::say!("wrote {}/offgrid.json", out.display());
    Ok(())
}
