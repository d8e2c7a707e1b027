//! `sweep --animate X_NEAR:WIDTH`: a sweep case run again with every tick
//! logged and written as the animation `bound` writes (`bound.gif`), one
//! GIF per verification (open loop when A* planned, replanning always), so
//! a case of the feasibility map is one command away from being watched.
//!
//! The case is [`run_case`] as the sweep runs it; each verification is
//! then run again with its ticks logged, and must end as the sweep's did
//! (the runs are deterministic), so the animation shows the run the map
//! reports.

use crate::sweep::{case_ground, run_case, verify_logged, SweepCase, SweepPlanner, Verification};
use crate::MeshToolError;
use canid_firmware::PlanMode;
use canid_host_sim::animation::{unfinished_touchdowns, write_animation, Fall, Run, Written};
use canid_plant::ApexState;
use canid_shared::mesh_table::MeshTable;
use std::path::{Path, PathBuf};

/// One animation written.
#[derive(Debug, Clone, PartialEq)]
pub struct Watched {
    /// The GIF.
    pub path: PathBuf,
    /// Open loop or replanning.
    pub mode: PlanMode,
    /// How the run ended (the sweep's verification).
    pub verification: Verification,
    /// What was written.
    pub written: Written,
}

/// The file name of a case's animation: `gap-X_NEAR-WIDTH-MODE.gif`.
pub fn file_name(x_near: f64, w_gap: f64, mode: PlanMode) -> String {
    let mode = match mode {
        PlanMode::OpenLoop => "open-loop",
        PlanMode::Replan => "replan",
    };
    format!("gap-{x_near}-{w_gap}-{mode}.gif")
}

/// Runs the case (`x_near`, `w_gap`) as the sweep does and writes the
/// animation of each of its verifications into `dir` at `speed`, planning
/// as `planner`.
pub fn animate_case(
    table: MeshTable<'static>,
    start: &ApexState,
    (x_near, w_gap): (f64, f64),
    planner: &SweepPlanner,
    dir: &Path,
    speed: f64,
) -> Result<(SweepCase, Vec<Watched>), MeshToolError> {
    let case = run_case(table, start, &[(x_near, w_gap)], planner);
    let (_, _, far, terrain) = case_ground(start, &[(x_near, w_gap)]);
    let mut watched = Vec::new();
    for (mode, expected) in [
        (PlanMode::OpenLoop, &case.open_loop),
        (PlanMode::Replan, &case.replan),
    ] {
        let Some(expected) = expected else {
            continue;
        };
        let (verification, run) = verify_logged(table, start, &terrain, far, mode, planner, true);
        let Some(mut run) = run else {
            return Err(MeshToolError::Internal("a logged verification kept no run"));
        };
        if verification != *expected {
            return Err(MeshToolError::Internal(
                "a verification run again ended otherwise than the sweep's",
            ));
        }
        let samples = run.closed_loop.trajectory.take().unwrap_or_default();
        let fall = run
            .fell
            .as_ref()
            .map(|reason| Fall::of(&run.closed_loop, reason));
        let unfinished = match fall {
            Some(_) => unfinished_touchdowns(&run.closed_loop),
            None => Vec::new(),
        };
        let mode_name = match mode {
            PlanMode::OpenLoop => "open loop",
            PlanMode::Replan => "replanning",
        };
        let title = format!("canid sweep case, gap {x_near}:{w_gap}, {mode_name}");
        let path = dir.join(file_name(x_near, w_gap, mode));
        let written = write_animation(
            &path,
            &Run {
                model: &run.closed_loop.sim.model,
                samples: &samples,
                steps: &run.steps,
                unfinished_touchdowns: &unfinished,
                terrain: &terrain,
                fall: fall.as_ref(),
                title: &title,
            },
            speed,
        )?;
        watched.push(Watched {
            path,
            mode,
            verification,
            written,
        });
    }
    Ok((case, watched))
}

/// `sweep --animate`: loads the mesh table and the start apex, runs each
/// case with [`animate_case`] into `dir` (created) and prints how each run
/// ended and what was written.
pub fn animate_cases(
    cases: &[(f64, f64)],
    mesh: &Path,
    limit_cycles: &Path,
    planner: &SweepPlanner,
    dir: &Path,
    speed: f64,
) -> Result<(), MeshToolError> {
    let table = canid_host_sim::files::load_table(mesh)?;
    let start = canid_host_sim::cycles::load_fixed_point(limit_cycles, "u1")?;
    std::fs::create_dir_all(dir).map_err(|source| MeshToolError::Write {
        path: dir.into(),
        source,
    })?;
    for &case in cases {
        let (result, watched) = animate_case(table, &start, case, planner, dir, speed)?;
        let plan = match &result.no_plan_reason {
            None => format!("A* planned {} steps", result.plan_length),
            Some(reason) => format!("no A* plan ({reason})"),
        };
        canid_host_sim::say!("gap {}:{}: {plan}", case.0, case.1);
        for w in watched {
            let v = &w.verification;
            canid_host_sim::say!(
                "  {:?}: {} after {} steps; wrote {} ({} frames, {:.2} s of playback)",
                w.mode,
                v.failure.as_deref().unwrap_or("crossed"),
                v.steps,
                w.path.display(),
                w.written.frames,
                w.written.duration_s
            );
        }
    }
    Ok(())
}
