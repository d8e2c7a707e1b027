//! The feasibility sweep of paper Fig. 9: for gaps of width `w_gap` whose near
//! edge lies `x_near` ahead of the front toe at the start apex (on the u1
//! limit cycle), plan with A* and verify the plan in closed loop, both open
//! loop (the paper's way: plan once) and replanning at every apex.

use canid_firmware::planner::GapTask;
use canid_firmware::FirmwareConfig;
use canid_firmware::{Navigator, PlanMode, Planner, PlannerConfig};
use canid_host_sim::closed_loop::{ClosedLoop, StepRecord};
use canid_host_sim::model::split;
use canid_host_sim::simulation::ContactEvent;
use canid_host_sim::{ApexState, Gap, Leg, Model, SimConfig, Terrain};
use canid_shared::mesh_table::MeshTable;
use canid_shared::{ControllerId, ModelParams};
use rayon::prelude::*;
use serde::Serialize;

/// How one closed-loop verification ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verification {
    /// True when the robot crossed and kept bounding.
    pub success: bool,
    /// The failure, when it fell.
    pub failure: Option<String>,
    /// Least distance of any touchdown to a gap edge, m.
    pub min_clearance_m: Option<f64>,
    /// Steps simulated.
    pub steps: usize,
}

/// One sweep case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepCase {
    /// Gap near edge ahead of the front toe at the start, m.
    pub x_near: f64,
    /// Gap width, m.
    pub w_gap: f64,
    /// A* found a plan.
    pub planned: bool,
    /// Plan length, steps.
    pub plan_length: usize,
    /// The plan's predicted least foothold clearance, m.
    pub predicted_min_clearance_m: Option<f64>,
    /// Why there was no plan.
    pub no_plan_reason: Option<String>,
    /// A* wall time, s (the one field that is not deterministic).
    pub astar_s: f64,
    /// Search nodes A* expanded.
    pub astar_expanded: u32,
    /// The plan run open loop.
    pub open_loop: Option<Verification>,
    /// Replanning at every apex.
    pub replan: Option<Verification>,
}

/// Least distance of the touchdowns to any gap edge, m.
fn edge_distance<'a>(touchdowns: impl Iterator<Item = &'a ContactEvent>, gaps: &[Gap]) -> f64 {
    let mut d = f64::INFINITY;
    for e in touchdowns {
        for g in gaps {
            d = d
                .min((e.position[0] - g.start).abs())
                .min((e.position[0] - g.end()).abs());
        }
    }
    d
}

/// Steps run after the rear hip has passed the far edge, to see the robot
/// back on its feet.
pub const STEPS_AFTER_GAP: usize = 8;

fn verify(
    table: MeshTable<'static>,
    start: &ApexState,
    terrain: &Terrain,
    far: f64,
    mode: PlanMode,
    recover: bool,
) -> Verification {
    verify_logged(table, start, terrain, far, mode, recover, false).0
}

/// A verification run kept to be watched (`sweep --animate`).
pub struct VerifiedRun {
    /// The closed loop as the run left it, its ticks logged.
    pub closed_loop: ClosedLoop,
    /// The steps it completed.
    pub steps: Vec<StepRecord>,
    /// Why it fell, if it did.
    pub fell: Option<String>,
}

/// The closed-loop verification of a plan through `terrain` (`far`: the
/// gap's far edge); with `log`, also the run itself, every tick logged.
pub fn verify_logged(
    table: MeshTable<'static>,
    start: &ApexState,
    terrain: &Terrain,
    far: f64,
    mode: PlanMode,
    recover: bool,
    log: bool,
) -> (Verification, Option<VerifiedRun>) {
    let mut navigator = Box::new(Navigator::new(table, PlannerConfig::default(), mode));
    navigator.recover = recover;
    let mut cl = ClosedLoop::new(
        Model::new(ModelParams::CANID),
        terrain.clone(),
        SimConfig::default(),
        &FirmwareConfig::default(),
        start,
        ControllerId::PRIMARY,
    )
    .with_navigator(navigator);
    if log {
        cl = cl.with_trajectory();
    }
    let mut records = Vec::new();
    let gaps = terrain.gaps().to_vec();
    let mut clearance = f64::INFINITY;
    let mut after = 0;
    let mut steps = 0;
    let mut failure = None;
    while steps < 40 {
        match cl.run_step() {
            Ok(step) => {
                steps += 1;
                clearance = clearance.min(edge_distance(step.footholds.iter(), &gaps));
                let past = step.end[canid_shared::Coordinate::X1.index()] > far;
                if log {
                    records.push(step);
                }
                if past {
                    after += 1;
                    if after >= STEPS_AFTER_GAP {
                        break;
                    }
                }
            }
            Err(e) => {
                // Footholds of the failing step count too (a toe in the gap).
                let touchdowns = cl.sim.contact_log.iter().filter(|e| e.touchdown);
                clearance = clearance.min(edge_distance(touchdowns, &gaps));
                failure = Some(e.to_string());
                break;
            }
        }
    }
    let run = log.then(|| VerifiedRun {
        closed_loop: cl,
        steps: records,
        fell: failure.clone(),
    });
    let verification = Verification {
        success: failure.is_none() && after >= STEPS_AFTER_GAP,
        failure: failure.or_else(|| {
            (after < STEPS_AFTER_GAP).then(|| "did not pass the gap in 40 steps".into())
        }),
        min_clearance_m: clearance.is_finite().then_some(clearance),
        steps,
    };
    (verification, run)
}

/// A case's gap: its near and far edges and the ground with it (flat for a
/// width of 0).
pub fn case_ground(start: &ApexState, x_near: f64, w_gap: f64) -> (f64, f64, Terrain) {
    let model = Model::new(ModelParams::CANID);
    let x = start.to_state(0.0);
    let front_toe = model.toe_position(Leg::Front, &split(&x).0)[0];
    let near = front_toe + x_near;
    let far = near + w_gap;
    let terrain = if w_gap > 0.0 {
        Terrain::with_gaps(vec![Gap {
            start: near,
            width: w_gap,
        }])
    } else {
        Terrain::flat()
    };
    (near, far, terrain)
}

/// Runs one case; `recover` as [`Navigator::recover`] in the replanning runs.
pub fn run_case(
    table: MeshTable<'static>,
    start: &ApexState,
    x_near: f64,
    w_gap: f64,
    recover: bool,
) -> SweepCase {
    let (near, far, terrain) = case_ground(start, x_near, w_gap);
    let gap = GapTask {
        near_edge: near as f32,
        far_edge: far as f32,
    };
    let mut planner: Box<Planner<16384>> = Box::new(Planner::new());
    let (start_node, _) = table.nearest(&start.to_vector().map(|v| v as f32));
    let t0 = std::time::Instant::now();
    let plan = planner.plan(&table, start_node, &gap, &PlannerConfig::default());
    let astar_s = t0.elapsed().as_secs_f64();
    let astar_expanded = plan.as_ref().map(|p| p.expanded).unwrap_or(0);
    let (planned, plan_length, predicted, reason) = match &plan {
        Ok(p) => (
            true,
            p.steps.len(),
            p.min_clearance
                .is_finite()
                .then_some(p.min_clearance as f64),
            None,
        ),
        Err(e) => (false, 0, None, Some(e.to_string())),
    };
    // Replanning runs even without a first plan: it may find a way once
    // the robot is under way.
    let open_loop =
        planned.then(|| verify(table, start, &terrain, far, PlanMode::OpenLoop, recover));
    let replan = Some(verify(
        table,
        start,
        &terrain,
        far,
        PlanMode::Replan,
        recover,
    ));
    SweepCase {
        x_near,
        w_gap,
        planned,
        plan_length,
        predicted_min_clearance_m: predicted,
        no_plan_reason: reason,
        astar_s,
        astar_expanded,
        open_loop,
        replan,
    }
}

/// The grid: x_near in [0, 2.8], w_gap in [0, 0.7], step 0.05 m (gaps of zero
/// width are left out: there is nothing to cross).
pub fn grid(step: f64) -> Vec<(f64, f64)> {
    let nx = (2.8 / step).round() as usize;
    let nw = (0.7 / step).round() as usize;
    let mut cases = Vec::new();
    for i in 0..=nx {
        for j in 1..=nw {
            cases.push((
                (i as f64 * step * 1e6).round() / 1e6,
                (j as f64 * step * 1e6).round() / 1e6,
            ));
        }
    }
    cases
}

/// Runs the sweep in parallel; results in grid order.
pub fn run_sweep(
    table: MeshTable<'static>,
    start: &ApexState,
    cases: &[(f64, f64)],
    recover: bool,
) -> Vec<SweepCase> {
    cases
        .par_iter()
        .map(|&(x, w)| run_case(table, start, x, w, recover))
        .collect()
}

/// The largest width guaranteed from each lookahead: for lookahead L, the
/// largest w such that every case with x_near >= L and w_gap <= w succeeded
/// (Fig. 10's line).
pub fn guaranteed_width(cases: &[SweepCase], ok: impl Fn(&SweepCase) -> bool) -> Vec<(f64, f64)> {
    let mut xs: Vec<f64> = cases.iter().map(|c| c.x_near).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let mut ws: Vec<f64> = cases.iter().map(|c| c.w_gap).collect();
    ws.sort_by(f64::total_cmp);
    ws.dedup();
    xs.iter()
        .map(|&l| {
            let mut best = 0.0;
            for &w in &ws {
                let all = cases
                    .iter()
                    .filter(|c| c.x_near >= l && c.w_gap <= w)
                    .all(&ok);
                if all {
                    best = w;
                } else {
                    break;
                }
            }
            (l, best)
        })
        .collect()
}
