//! The 4-DOF forms of `mesh` and `sweep` (paper Sec. III-C/D).

use canid_mesh_tables::four_dof::mesh::{mesh_four_dof, FourDofMap};
use canid_mesh_tables::MeshToolError;
use std::path::Path;

/// The 4-DOF mesh's default node cap (see the README for why it is needed).
pub const MAX_NODES: usize = 30_000;

/// `mesh --model 4dof`: Alg. 1 from the controllers' fixed points; writes
/// the summary JSON (no wall times in it, so it regenerates byte for byte).
pub fn mesh(
    dthr: f64,
    max_nodes: usize,
    controllers: &Path,
    out: &Path,
) -> Result<(), MeshToolError> {
    if max_nodes == 0 {
        return Err(MeshToolError::Argument(
            "--max-nodes 0: must be at least 1".into(),
        ));
    }
    let map = FourDofMap::from_file(controllers)?;
    let start = std::time::Instant::now();
    let (_, summary) = mesh_four_dof(&map, dthr, max_nodes, &())?;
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
    super::write_json(out, &summary)?;
    canid_host_sim::say!("wrote {}", out.display());
    Ok(())
}

/// What `sweep --model 4dof` is given.
pub struct SweepArgs {
    /// Output directory.
    pub out: std::path::PathBuf,
    /// controllers.json.
    pub controllers: std::path::PathBuf,
    /// The mesh's d_thr.
    pub dthr: f64,
    /// x_near step, m.
    pub x_step: f64,
    /// w_gap step, m.
    pub width_step: f64,
    /// The 8-DOF sweep.json for Fig. 10's black line.
    pub eight_dof_sweep: std::path::PathBuf,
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
        .map_err(|e| MeshToolError::Argument(format!("{}: {e}", path.display())))?;
    let json: serde_json::Value = serde_json::from_str(&text)?;
    let line = json
        .pointer("/summary/guaranteed_width_replan")
        .and_then(serde_json::Value::as_array)
        .ok_or_else(|| {
            MeshToolError::Argument(format!(
                "{}: no summary.guaranteed_width_replan",
                path.display()
            ))
        })?;
    Ok(line
        .iter()
        .filter_map(|p| Some((p.get(0)?.as_f64()?, p.get(1)?.as_f64()?)))
        .collect())
}

/// `sweep --model 4dof`: remesh, plan every case of the Fig. 5 grid with
/// the eqs.-(10-13) A*, verify each plan; writes sweep.json (no wall times:
/// it regenerates byte for byte), Fig. 5 and Fig. 10.
pub fn sweep(args: &SweepArgs) -> Result<(), MeshToolError> {
    use canid_mesh_tables::figures::{feasibility_map, feasible_set_plot};
    use canid_mesh_tables::four_dof::sweep::{grid, run_sweep, FourDofGraph, STEPS_AFTER_PLAN};
    use canid_mesh_tables::sweep::guaranteed_width;
    use plotters::style::RGBColor;
    let eight = eight_dof_line(&args.eight_dof_sweep)?;
    let map = FourDofMap::from_file(&args.controllers)?;
    let t0 = std::time::Instant::now();
    let (mesh, _) = mesh_four_dof(&map, args.dthr, MAX_NODES, &())?;
    let meshed = t0.elapsed().as_secs_f64();
    let graph = FourDofGraph::new(mesh, map.nominal_index()?);
    let config = canid_firmware::PlannerConfig::four_dof();
    let cases = grid(args.x_step, args.width_step, MAX_WIDTH);
    let results = run_sweep(&map, &graph, &config, &cases)?;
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
        x_near_step_m: args.x_step,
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
    super::create_dir_all(&args.out)?;
    feasibility_map(
        &args.out.join("fig5-feasibility.png"),
        "4-DOF: A* plans (eqs. 10-13) run open loop",
        &results,
        |c| c.open_loop.as_ref(),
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
            (
                "4-DOF, ours (guaranteed width)",
                &summary.guaranteed_width,
                RGBColor(210, 30, 30),
                true,
            ),
            (
                "4-DOF, ours, x_near within 0.5 m of the lookahead",
                &summary.guaranteed_width_within_window,
                RGBColor(240, 140, 40),
                true,
            ),
            (
                "8-DOF, ours (replanning, results/sweep)",
                &eight,
                RGBColor(0, 0, 0),
                false,
            ),
            (
                "paper, 4-DOF (0.18 m to 0.5 m)",
                &PAPER_FOUR_DOF,
                RGBColor(240, 150, 150),
                true,
            ),
            (
                "paper, 8-DOF (0.04 m to 0.5 m, then 0.375 m)",
                &super::PAPER_GUARANTEED_WIDTH,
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
