//! `canid-mesh-tables`: offline tools.

use canid_firmware::FirmwareConfig;
use canid_mesh_tables::limit_cycle::{crude_apex, settle_guess};
use canid_mesh_tables::{find_limit_cycle, LimitCycle, MeshToolError, NewtonSettings};
use canid_plant::{Model, SimConfig};
use canid_shared::{ControllerId, ControllerSet, ModelParams};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod four_dof_cli;

#[derive(Parser)]
#[command(
    name = "canid-mesh-tables",
    about = "canid offline tools: limit cycles, meshing, sweeps, the 4-DOF controller search"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Find the apex-to-apex fixed point of each of the eight controllers by
    /// Newton-Raphson and the eigenvalues of the Poincare map's Jacobian.
    LimitCycle {
        /// Where to write the JSON.
        #[arg(long, default_value = "results/limit-cycles.json")]
        out: PathBuf,
        /// Relative finite-difference step of the Jacobian.
        #[arg(long, default_value_t = NewtonSettings::default().fd_step, value_parser = parse_positive)]
        fd_step: f64,
        /// Newton stops when max |P(x) - x| is below this.
        #[arg(long, default_value_t = NewtonSettings::default().tolerance, value_parser = parse_positive)]
        tolerance: f64,
    },
    /// Mesh the reachable apex states (paper Alg. 1) and write the compact
    /// table the planner and the firmware read.
    Mesh {
        /// The model: the 8-DOF table (Sec. IV) or the 4-DOF mesh of
        /// Sec. III-C (writes results/4dof/mesh.json).
        #[arg(long, value_enum, default_value_t = ModelKind::EightDof)]
        model: ModelKind,
        /// Distance threshold d_thr of eq. (1), in units of sigma (8-DOF
        /// default 2.2 for the extended controllers, 2 for the paper's: the
        /// paper's 0.5 makes a mesh too large for us, and at 2.2 the extended
        /// table fits the 512 KiB table budget, see the README; 4-DOF
        /// default 0.2: the paper's 5e-3 does not close, see the README).
        #[arg(long, value_parser = parse_dthr)]
        dthr: Option<f64>,
        /// Stop with an error when the mesh grows past this many nodes (4-DOF
        /// default 30000).
        #[arg(long)]
        max_nodes: Option<usize>,
        /// The 4-DOF controllers (their fixed points seed the mesh).
        #[arg(long, default_value = "results/4dof/controllers.json")]
        controllers: PathBuf,
        /// Starts each transition is simulated from (the node's own state
        /// and states in its cell), for the table's risk and spreads.
        #[arg(long, default_value_t = canid_mesh_tables::mesh::samples::SAMPLES, value_parser = parse_samples)]
        samples: usize,
        /// Where to write the table (8-DOF; default
        /// mesh-tables/tables/canid8.mesh, with --controller-set paper
        /// canid8-paper.mesh) or the summary (4-DOF; default
        /// results/4dof/mesh.json).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The limit-cycle file whose u1 fixed point seeds the mesh.
        #[arg(long, default_value = canid_host_sim::cycles::DEFAULT_PATH)]
        limit_cycles: PathBuf,
        /// 8-DOF: the controllers to mesh over: `paper` (the seven of Sec.
        /// IV-D) or `extended` (those and fl+10).
        #[arg(long, default_value = "extended", value_parser = parse_controller_set)]
        controller_set: ControllerSet,
        /// 8-DOF, an experiment: mesh under the step-to-step apex feedback
        /// designed with this effort weight (as `basin --feedback
        /// --effort`). The table does not hold the gain: sweep it with the
        /// same --feedback-effort. Needs --out (the committed tables are
        /// the plain firmware's).
        #[arg(long, value_parser = parse_effort, requires = "out")]
        feedback_effort: Option<f64>,
    },
    /// What a controller set can cross at all: every sequence of up to
    /// --depth controllers, then u1, simulated exactly from the u1 apex (no
    /// mesh, no planner). Prints the crossing sequences, the widest
    /// clearance first.
    Reach {
        /// A gap as X_NEAR:WIDTH, m, X_NEAR ahead of the front toe at the
        /// start apex, as in the sweep (repeatable).
        #[arg(long, value_name = "X_NEAR:WIDTH", required = true, value_parser = canid_host_sim::arguments::parse_gap)]
        gap: Vec<(f64, f64)>,
        /// The controllers: `paper` or `extended`.
        #[arg(long, default_value = "extended", value_parser = parse_controller_set)]
        controller_set: ControllerSet,
        /// Maneuver steps searched before u1 takes over (1 to 4: the
        /// search grows as the set's size to this power).
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(1..=4))]
        depth: u8,
        /// Sequences printed.
        #[arg(long, default_value_t = 5)]
        show: usize,
        /// The limit-cycle file (the start apex).
        #[arg(long, default_value = canid_host_sim::cycles::DEFAULT_PATH)]
        limit_cycles: PathBuf,
    },
    /// What the primary gait recovers from: perturbed apex states (speed,
    /// height, pitch, pitch rate, spine) and every maneuver sequence of
    /// one to three steps from the u1 fixed point, each followed by 20
    /// steps of u1; with --feedback, under the step-to-step apex feedback
    /// (an LQR designed here). Writes a JSON report.
    Basin {
        /// Run under the apex feedback (designed on the u1 apex map's
        /// finite-difference Jacobians).
        #[arg(long)]
        feedback: bool,
        /// The feedback design's weight on each controller parameter, per
        /// deg^2 (the state's is 1 per sigma^2 of the mesh).
        #[arg(long, default_value_t = 1.0, value_parser = parse_effort, requires = "feedback")]
        effort: f64,
        /// The feedback's correction limit, deg (`mesh` and `sweep` use 5).
        #[arg(long, default_value_t = FEEDBACK_LIMIT_DEG as f64, value_parser = parse_limit_deg, requires = "feedback")]
        limit_deg: f64,
        /// The controllers of the sequences: `paper` or `extended`.
        #[arg(long, default_value = "extended", value_parser = parse_controller_set)]
        controller_set: ControllerSet,
        /// The mesh table whose sigma and d_thr measure the distance back
        /// to the fixed point.
        #[arg(long, default_value = "mesh-tables/tables/canid8.mesh")]
        mesh: PathBuf,
        /// The limit-cycle file (the fixed point).
        #[arg(long, default_value = canid_host_sim::cycles::DEFAULT_PATH)]
        limit_cycles: PathBuf,
        /// Where to write the report [default: results/basin.json, or
        /// results/basin-feedback.json with --feedback].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The gap feasibility sweep (paper Fig. 9): plan, then verify in closed
    /// loop open loop and replanning; writes sweep.json and the figures.
    Sweep {
        /// The model: the 8-DOF table (Fig. 9) or the 4-DOF mesh (Fig. 5,
        /// remeshed from the controllers; writes results/4dof/sweep.json,
        /// fig5-feasibility.png and fig10-feasible-set.png).
        #[arg(long, value_enum, default_value_t = ModelKind::EightDof)]
        model: ModelKind,
        /// Output directory (default results/sweep, 4-DOF results/4dof).
        #[arg(long)]
        out: Option<PathBuf>,
        /// 4-DOF: the controllers.
        #[arg(long, default_value = "results/4dof/controllers.json")]
        controllers: PathBuf,
        /// 4-DOF: the mesh's d_thr.
        #[arg(long, value_parser = parse_dthr)]
        dthr: Option<f64>,
        /// 4-DOF: the w_gap step of the grid, m (0.01 to 0.1; widths up to 0.5 m).
        #[arg(long, default_value_t = 0.02, value_parser = parse_width_step)]
        width_step: f64,
        /// 4-DOF: the 8-DOF sweep whose guaranteed width (replanning) Fig. 10 shows.
        #[arg(long, default_value = "results/sweep/sweep.json")]
        eight_dof_sweep: PathBuf,
        /// The mesh table.
        #[arg(long, default_value = "mesh-tables/tables/canid8.mesh")]
        mesh: PathBuf,
        /// Grid step, m (0.01 to 0.7).
        #[arg(long, default_value_t = 0.05, value_parser = parse_grid_step)]
        step: f64,
        /// The limit-cycle file (the start apex).
        #[arg(long, default_value = canid_host_sim::cycles::DEFAULT_PATH)]
        limit_cycles: PathBuf,
        /// In which modes the runs steer back to a goal through the mesh
        /// once the gap is behind (`policy`: as the planner's policy has
        /// it: the default one steers back in both modes once the plan has
        /// run out, the paper's planner, `--paper-planner`, in replanning
        /// only, at every apex; `open-loop`: the default's rule before
        /// replanning steered back too).
        #[arg(long, value_enum, default_value_t = canid_mesh_tables::sweep::Recovery::Policy)]
        recovery: canid_mesh_tables::sweep::Recovery,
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
        /// 8-DOF, an experiment: run the firmware under the step-to-step
        /// apex feedback designed with this effort weight (for a table
        /// made with `mesh --feedback-effort` and the same weight). Needs
        /// --out and --mesh (the committed sweeps are the plain firmware's).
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
    },
    /// The step-length controllers of paper Sec. III-B: Newton-Raphson with
    /// the Armijo rule (Alg. 3, Fig. 4) for nine desired step lengths 5 cm
    /// apart around the nominal bound, and each controller's fixed point and
    /// eigenvalues (docs/four-dof-model.md).
    Controllers {
        /// The model (the 8-DOF controllers are given: see limit-cycle).
        #[arg(long, value_enum, default_value_t = ModelKind::FourDof)]
        model: ModelKind,
        /// Where to write the JSON.
        #[arg(long, default_value = "results/4dof/controllers.json")]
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
        /// far apart, cm (5: straight from one offset to the next).
        #[arg(long, default_value_t = 5.0)]
        continuation_cm: f64,
    },
    /// The random sample of 4-DOF controllers the nominal bound was chosen
    /// from: each settles 40 steps, Newton finds its fixed point, and the
    /// stable bounds with a true apex at 1-3 m/s are ranked by spectral radius.
    NominalSample {
        /// The model (only the 4-DOF model has one).
        #[arg(long, value_enum, default_value_t = ModelKind::FourDof)]
        model: ModelKind,
        /// Where to write the JSON.
        #[arg(long, default_value = "results/4dof/nominal-sample.json")]
        out: PathBuf,
        /// How many (controller, apex) pairs to draw.
        #[arg(long, default_value_t = 60_000)]
        samples: usize,
        /// The generator's seed.
        #[arg(long, default_value_t = 11)]
        seed: u64,
    },
}

fn nominal_sample(
    model: ModelKind,
    out: PathBuf,
    samples: usize,
    seed: u64,
) -> Result<(), MeshToolError> {
    use canid_mesh_tables::four_dof::sample::{sample_nominal, SampleBox};
    use canid_mesh_tables::four_dof::section::StepMap;
    four_dof_only("nominal-sample", model)?;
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
    write_json(&out, &sample)?;
    canid_host_sim::say!(
        "wrote {} in {:.1} s",
        out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn controllers(
    model: ModelKind,
    out: PathBuf,
    from_nominal: bool,
    fixed_point_update: bool,
    continuation_cm: f64,
) -> Result<(), MeshToolError> {
    if !(continuation_cm.is_finite() && (0.1..=5.0).contains(&continuation_cm)) {
        return Err(MeshToolError::Argument(format!(
            "--continuation-cm {continuation_cm}: must be between 0.1 and 5"
        )));
    }
    use canid_mesh_tables::four_dof::nominal::{NOMINAL, NOMINAL_GUESS};
    use canid_mesh_tables::four_dof::search::{SearchSettings, StateUpdate};
    use canid_mesh_tables::four_dof::section::StepMap;
    use canid_mesh_tables::four_dof::study::{run_study, StudySettings, WarmStart};
    four_dof_only("controllers", model)?;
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
    write_json(&out, &study)?;
    canid_host_sim::say!(
        "wrote {} in {wall:.1} s on {} threads",
        out.display(),
        rayon::current_num_threads().min(2)
    );
    Ok(())
}

/// `--recovery`, or `none` with `--no-recovery`.
fn recovery_of(
    recovery: canid_mesh_tables::sweep::Recovery,
    no_recovery: bool,
) -> canid_mesh_tables::sweep::Recovery {
    if no_recovery {
        canid_mesh_tables::sweep::Recovery::None
    } else {
        recovery
    }
}

/// Which model a command works on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ModelKind {
    /// The 4-DOF model of paper Sec. III.
    #[value(name = "4dof")]
    FourDof,
    /// The 8-DOF model of paper Sec. IV.
    #[value(name = "8dof")]
    EightDof,
}

/// The error for a command that has no 8-DOF form.
fn four_dof_only(command: &str, model: ModelKind) -> Result<(), MeshToolError> {
    match model {
        ModelKind::FourDof => Ok(()),
        ModelKind::EightDof => Err(MeshToolError::Argument(format!(
            "{command} --model 8dof: only the 4-DOF model has this command"
        ))),
    }
}

/// The paper's guaranteed width for the 8-DOF maneuvers (Fig. 10's black
/// line as its text states it): about 0.04 m for a lookahead of 0-0.5 m,
/// 0.375 m beyond.
const PAPER_GUARANTEED_WIDTH: [(f64, f64); 3] = [(0.0, 0.04), (0.5, 0.375), (2.8, 0.375)];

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
    mean_plan_length: f64,
    astar_mean_s: f64,
    astar_max_s: f64,
    guaranteed_width_open_loop: Vec<(f64, f64)>,
    guaranteed_width_replan: Vec<(f64, f64)>,
}

#[derive(serde::Serialize)]
struct SweepFile {
    summary: SweepSummary,
    cases: Vec<canid_mesh_tables::sweep::SweepCase>,
}

fn sweep(
    out: PathBuf,
    mesh: PathBuf,
    step: f64,
    limit_cycles: PathBuf,
    mut planner: canid_mesh_tables::sweep::SweepPlanner,
    off_grid: Option<(usize, u64)>,
    feedback_effort: Option<f64>,
) -> Result<(), MeshToolError> {
    let paper_planner = planner.policy.config == canid_firmware::PlannerConfig::paper();
    use canid_mesh_tables::figures::{feasibility_map, guaranteed_width_plot};
    use canid_mesh_tables::sweep::{grid, guaranteed_width, run_sweep};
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
    let results = run_sweep(table, &start, &cases, &planner);
    let wall = t0.elapsed().as_secs_f64();
    let planned: Vec<_> = results.iter().filter(|c| c.planned).collect();
    let ok =
        |v: &Option<canid_mesh_tables::sweep::Verification>| v.as_ref().is_some_and(|v| v.success);
    let after = |v: &Option<canid_mesh_tables::sweep::Verification>| {
        v.as_ref().and_then(|v| v.fell_after_gap) == Some(true)
    };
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
        mean_plan_length: planned.iter().map(|c| c.plan_length as f64).sum::<f64>()
            / planned.len().max(1) as f64,
        astar_mean_s: results.iter().map(|c| c.astar_s).sum::<f64>() / results.len().max(1) as f64,
        astar_max_s: results.iter().map(|c| c.astar_s).fold(0.0, f64::max),
        guaranteed_width_open_loop: guaranteed_width(&results, |c| ok(&c.open_loop)),
        guaranteed_width_replan: guaranteed_width(&results, |c| ok(&c.replan)),
    };
    create_dir_all(&out)?;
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
    feasibility_map(
        &out.join("fig9-open-loop.png"),
        "A* plans run open loop (the paper's way)",
        &results,
        |c| c.open_loop.as_ref(),
    )?;
    feasibility_map(
        &out.join("fig9-replan.png"),
        "Replanning at the apexes",
        &results,
        |c| c.replan.as_ref(),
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
    write(&out.join("sweep.json"), json + "\n")?;
    canid_host_sim::say!("wrote {}/sweep.json and three figures", out.display());
    Ok(())
}

struct BasinArgs {
    /// The feedback design's effort and limit, when it is on.
    feedback: Option<(f64, f32)>,
    set: ControllerSet,
    mesh: PathBuf,
    limit_cycles: PathBuf,
    out: PathBuf,
}

fn basin(args: &BasinArgs) -> Result<(), MeshToolError> {
    use canid_mesh_tables::basin::{measure, Basin, DIRECTIONS, STEPS_AFTER};
    let table = canid_host_sim::files::load_table(&args.mesh)?;
    let fixed_point = canid_host_sim::cycles::load_fixed_point(&args.limit_cycles, "u1")?;
    let t0 = std::time::Instant::now();
    let (firmware, design) = match args.feedback {
        Some((effort, limit)) => {
            let (firmware, d) = feedback_firmware(&fixed_point, effort, limit)?;
            (firmware, Some(d))
        }
        None => (canid_firmware::FirmwareConfig::default(), None),
    };
    let report = measure(&firmware, &table, &fixed_point, args.set, 3);
    canid_host_sim::say!(
        "{} ({}), then {STEPS_AFTER} steps of u1, {}, in {:.1} s:",
        if design.is_some() {
            "under the apex feedback"
        } else {
            "the paper's controllers as they are"
        },
        args.set.name(),
        "stood / of those back within d_thr of the fixed point",
        t0.elapsed().as_secs_f64()
    );
    for d in &DIRECTIONS {
        let of_direction = report.in_direction(d.name);
        let (stood, back) = Basin::counts(&of_direction);
        let invalid = of_direction.iter().filter(|o| !o.valid_start).count();
        canid_host_sim::say!(
            "  {:<10} {stood:>2} / {back:>2} of {:>2}; every amount up to +-{} {} stood{}",
            d.name,
            of_direction.len() - invalid,
            report.largest_stood(d),
            d.unit,
            if invalid > 0 {
                format!(" ({invalid} more put a toe below the ground: not run)")
            } else {
                String::new()
            }
        );
    }
    for length in 1..=3 {
        let of_length = report.of_length(length);
        let (stood, back) = Basin::counts(&of_length);
        canid_host_sim::say!(
            "  {length} maneuver step{}: {stood} / {back} of {}",
            if length == 1 { " " } else { "s" },
            of_length.len()
        );
    }
    write_json(
        &args.out,
        &serde_json::json!({ "design": design, "basin": report }),
    )?;
    canid_host_sim::say!("wrote {}", args.out.display());
    Ok(())
}

fn reach(
    gaps: &[(f64, f64)],
    set: ControllerSet,
    depth: usize,
    show: usize,
    limit_cycles: &Path,
) -> Result<(), MeshToolError> {
    let start = canid_host_sim::cycles::load_fixed_point(limit_cycles, "u1")?;
    let t0 = std::time::Instant::now();
    let (gaps, reach) = canid_mesh_tables::reach::case(set, &start, gaps, depth);
    canid_host_sim::say!(
        "{} controllers ({}), up to {depth} maneuver steps then u1, gaps at {}: {} crossing sequences ({} steps simulated in {:.1} s)",
        set.name(),
        controller_names(set),
        gaps.iter()
            .map(|g| format!("{:.3}-{:.3} m", g.start, g.end()))
            .collect::<Vec<_>>()
            .join(", "),
        reach.crossings.len(),
        reach.simulated_steps,
        t0.elapsed().as_secs_f64()
    );
    if reach.ran_out > 0 {
        canid_host_sim::say!(
            "  {} sequences were still short of the last gap {} steps in: a gap that far is beyond this search",
            reach.ran_out,
            depth + 12
        );
    }
    for c in reach.crossings.iter().take(show) {
        canid_host_sim::say!(
            "  clearance {:.3} m: {}",
            c.clearance,
            c.controllers
                .iter()
                .map(|u| u.name())
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    Ok(())
}

/// Reports and writes an off-grid sweep (`offgrid.json`).
fn write_off_grid(
    out: &Path,
    seed: u64,
    singles: usize,
    summary: SweepSummary,
    results: Vec<canid_mesh_tables::sweep::SweepCase>,
) -> Result<(), MeshToolError> {
    let ok =
        |v: &Option<canid_mesh_tables::sweep::Verification>| v.as_ref().is_some_and(|v| v.success);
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
        cases: Vec<canid_mesh_tables::sweep::SweepCase>,
    }
    let json = serde_json::to_string_pretty(&OffGridFile {
        seed,
        summary,
        cases: results,
    })?;
    write(&out.join("offgrid.json"), json + "\n")?;
    canid_host_sim::say!("wrote {}/offgrid.json", out.display());
    Ok(())
}

struct Bar(indicatif::ProgressBar);

impl canid_mesh_tables::mesh::Progress for Bar {
    fn update(&self, done: u64, total: u64, nodes: usize) {
        self.0.set_length(total);
        self.0.set_position(done);
        self.0.set_message(format!("{nodes} nodes"));
    }
}

/// Creates `dir` and its parents.
pub(crate) fn create_dir_all(dir: &Path) -> Result<(), MeshToolError> {
    std::fs::create_dir_all(dir).map_err(|source| MeshToolError::Write {
        path: dir.into(),
        source,
    })
}

/// Writes `bytes` to `path`.
pub(crate) fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), MeshToolError> {
    std::fs::write(path, bytes).map_err(|source| MeshToolError::Write {
        path: path.into(),
        source,
    })
}

fn mesh(
    dthr: f64,
    out: PathBuf,
    limit_cycles: PathBuf,
    max_nodes: usize,
    samples: usize,
    controllers: ControllerSet,
    feedback_effort: Option<f64>,
) -> Result<(), MeshToolError> {
    use canid_mesh_tables::mesh::canid8::{reachable_scaling, table_contents, StepContext};
    use canid_mesh_tables::mesh::generate;
    use canid_mesh_tables::mesh::samples::{
        sample_transitions, verify_goals, GOAL_RADIUS, GOAL_STEPS,
    };
    let seed = canid_host_sim::cycles::load_fixed_point(&limit_cycles, "u1")?;
    let firmware = match feedback_effort {
        Some(effort) => feedback_firmware(&seed, effort, FEEDBACK_LIMIT_DEG)?.0,
        None => FirmwareConfig::default(),
    };
    let ctx = StepContext {
        model: Model::new(ModelParams::CANID),
        config: SimConfig::default(),
        firmware,
        controllers,
    };
    let start = std::time::Instant::now();
    let (mean, sigma) = reachable_scaling(&ctx, &seed);
    let scaling_s = start.elapsed().as_secs_f64();
    let bar = indicatif::ProgressBar::new(7);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} steps, {msg}",
        )
        .map_err(|e| MeshToolError::Progress(e.to_string()))?,
    );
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
    let (candidates, goals) = verify_goals(&ctx, &mut mesh, samples, GOAL_RADIUS, GOAL_STEPS)?;
    if !mesh.goal[0] {
        return Err(MeshToolError::Unstable);
    }
    let wall = start.elapsed().as_secs_f64();
    let bytes = canid_shared::mesh_table::encode(&table_contents(&mesh, GOAL_STEPS))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dir_all(dir)?;
    }
    write(&out, &bytes)?;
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
        "goals: {goals} of {candidates} nodes within {GOAL_RADIUS} d_thr of the limit cycle keep bounding {GOAL_STEPS} u1 steps from all their starts"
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

fn run(cli: Cli) -> Result<(), MeshToolError> {
    match cli.command {
        Command::Mesh {
            model: ModelKind::FourDof,
            feedback_effort: Some(_),
            ..
        }
        | Command::Sweep {
            model: ModelKind::FourDof,
            feedback_effort: Some(_),
            ..
        } => Err(MeshToolError::Argument(
            "--feedback-effort: the apex feedback is the 8-DOF firmware's".into(),
        )),
        Command::Mesh {
            model: ModelKind::EightDof,
            dthr,
            out,
            limit_cycles,
            max_nodes,
            samples,
            controllers: _,
            controller_set,
            feedback_effort,
        } => mesh(
            dthr.unwrap_or(default_dthr(controller_set)),
            out.unwrap_or_else(|| default_table(controller_set).into()),
            limit_cycles,
            max_nodes.unwrap_or(65_000),
            samples,
            controller_set,
            feedback_effort,
        ),
        Command::Mesh {
            model: ModelKind::FourDof,
            dthr,
            out,
            max_nodes,
            controllers,
            ..
        } => four_dof_cli::mesh(
            dthr.unwrap_or(canid_mesh_tables::four_dof::mesh::DISTANCE_THRESHOLD),
            max_nodes.unwrap_or(four_dof_cli::MAX_NODES),
            &controllers,
            &out.unwrap_or_else(|| "results/4dof/mesh.json".into()),
        ),
        Command::Basin {
            feedback,
            effort,
            limit_deg,
            controller_set,
            mesh,
            limit_cycles,
            out,
        } => basin(&BasinArgs {
            feedback: feedback.then_some((effort, limit_deg as f32)),
            set: controller_set,
            mesh,
            limit_cycles,
            // Each report has its own file, so that the README's two
            // commands do not overwrite each other.
            out: out.unwrap_or_else(|| {
                PathBuf::from(if feedback {
                    "results/basin-feedback.json"
                } else {
                    "results/basin.json"
                })
            }),
        }),
        Command::Reach {
            gap,
            controller_set,
            depth,
            show,
            limit_cycles,
        } => reach(&gap, controller_set, depth as usize, show, &limit_cycles),
        Command::Sweep {
            model: ModelKind::FourDof,
            out,
            step,
            controllers,
            dthr,
            width_step,
            eight_dof_sweep,
            ..
        } => four_dof_cli::sweep(&four_dof_cli::SweepArgs {
            out: out.unwrap_or_else(|| "results/4dof".into()),
            controllers,
            dthr: dthr.unwrap_or(canid_mesh_tables::four_dof::mesh::DISTANCE_THRESHOLD),
            x_step: step,
            width_step,
            eight_dof_sweep,
        }),
        Command::Sweep {
            model: ModelKind::EightDof,
            mesh,
            limit_cycles,
            recovery,
            no_recovery,
            paper_planner,
            planner_nodes,
            animate,
            animation_dir,
            animation_speed,
            ..
        } if !animate.is_empty() => canid_mesh_tables::watch::animate_cases(
            &animate,
            &mesh,
            &limit_cycles,
            &canid_mesh_tables::sweep::SweepPlanner::new(
                paper_planner,
                recovery_of(recovery, no_recovery),
                planner_nodes,
            ),
            &animation_dir,
            animation_speed,
        ),
        Command::Sweep {
            model: ModelKind::EightDof,
            out,
            mesh,
            step,
            limit_cycles,
            recovery,
            no_recovery,
            paper_planner,
            off_grid,
            seed,
            planner_nodes,
            feedback_effort,
            ..
        } => sweep(
            out.unwrap_or_else(|| "results/sweep".into()),
            mesh,
            step,
            limit_cycles,
            canid_mesh_tables::sweep::SweepPlanner::new(
                paper_planner,
                recovery_of(recovery, no_recovery),
                planner_nodes,
            ),
            off_grid.map(|n| (n as usize, seed)),
            feedback_effort,
        ),
        Command::Controllers {
            model,
            out,
            from_nominal,
            fixed_point_update,
            continuation_cm,
        } => controllers(
            model,
            out,
            from_nominal,
            fixed_point_update,
            continuation_cm,
        ),
        Command::NominalSample {
            model,
            out,
            samples,
            seed,
        } => nominal_sample(model, out, samples, seed),
        Command::LimitCycle {
            out,
            fd_step,
            tolerance,
        } => {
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
                if let Ok(settled) =
                    settle_guess(&model, &config, &firmware, id, &primary.fixed_point, 30)
                {
                    let other =
                        find_limit_cycle(&model, &config, &firmware, id, &settled, &settings);
                    if rank(&other).partial_cmp(&rank(&best)) == Some(std::cmp::Ordering::Greater) {
                        best = other;
                    }
                }
                cycles.push(best);
            }
            canid_host_sim::say!(
                "{:<6} {:>22} {:>5} {:>9} {:>7} {:>7} {:>7} {:>8} {:>6}",
                "name",
                "u_deg",
                "conv",
                "residual",
                "v m/s",
                "step m",
                "T s",
                "|l|max",
                "stable"
            );
            for c in &cycles {
                canid_host_sim::say!(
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
            write_json(&out, &cycles)?;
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
    }
}

fn parse_samples(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(v) if (1..=64).contains(&v) => Ok(v),
        _ => Err(format!("'{s}': the samples per transition must be 1 to 64")),
    }
}

fn parse_width_step(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && (0.01..=0.1).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{v}: the width step must be between 0.01 and 0.1 m"
        ))
    }
}

fn parse_number(s: &str) -> Result<f64, String> {
    s.parse().map_err(|_| format!("'{s}': not a number"))
}

/// The 8-DOF mesh's default d_thr for a controller set: 2 for the paper's
/// seven; 2.2 for the extended set, whose table at 2 (4330 nodes, 672 KiB)
/// is beyond the 512 KiB table budget (2758 nodes, 428 KiB at 2.2).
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

/// A set's controllers by name, space separated (`u1 rl+5 ...`).
fn controller_names(set: ControllerSet) -> String {
    set.ids().map(|u| u.name()).collect::<Vec<_>>().join(" ")
}

fn parse_controller_set(s: &str) -> Result<ControllerSet, String> {
    ControllerSet::from_name(s)
        .ok_or_else(|| format!("{s}: the controller set is `paper` or `extended`"))
}

fn parse_dthr(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && v > 0.0 && v <= 100.0 {
        Ok(v)
    } else {
        Err(format!("{v}: d_thr must be above 0 and at most 100"))
    }
}

fn parse_grid_step(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && (0.01..=0.7).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v}: the grid step must be between 0.01 and 0.7 m"))
    }
}

/// Writes `value` as pretty JSON (and a final newline) to `out`, making its
/// directory if needed.
fn write_json(out: &Path, value: &impl serde::Serialize) -> Result<(), MeshToolError> {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dir_all(dir)?;
    }
    let json = serde_json::to_string_pretty(value)?;
    write(out, json + "\n")
}

/// The apex feedback's correction limit in `mesh` and `sweep`, deg (the
/// default of `basin --limit-deg`).
const FEEDBACK_LIMIT_DEG: f32 = 5.0;

/// The firmware under the apex feedback of `effort` and `limit` (deg) at
/// the u1 fixed point `seed`, and its design, said on the terminal.
fn feedback_firmware(
    seed: &canid_plant::ApexState,
    effort: f64,
    limit: f32,
) -> Result<(FirmwareConfig, canid_mesh_tables::apex_feedback::Design), MeshToolError> {
    let (firmware, design) =
        canid_mesh_tables::apex_feedback::firmware_with_feedback(seed, effort, limit)
            .map_err(MeshToolError::FeedbackDesign)?;
    let top = |v: &[f64]| {
        v.iter()
            .take(3)
            .map(|l| format!("{l:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    canid_host_sim::say!(
        "apex feedback (LQR, effort {effort} per deg^2, limit {limit} deg): largest |eigenvalues| {} on u1 alone, {} under the feedback",
        top(&design.open_loop_eigenvalue_abs),
        top(&design.closed_loop_eigenvalue_abs)
    );
    Ok((firmware, design))
}

fn parse_effort(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}': not a number"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v}: the effort weight must be above 0"))
    }
}

fn parse_limit_deg(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}': not a number"))?;
    if v.is_finite() && v > 0.0 && v <= 30.0 {
        Ok(v)
    } else {
        Err(format!(
            "{v}: the correction limit must be above 0 and at most 30 deg"
        ))
    }
}

fn parse_positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}': not a number"))?;
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(v)
    } else {
        Err(format!("{v}: must be above 0 and below 1"))
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ MeshToolError::Argument(_)) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
