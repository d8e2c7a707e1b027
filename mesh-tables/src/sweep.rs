//! The feasibility sweep of paper Fig. 9: for gaps of width `w_gap` whose near
//! edge lies `x_near` ahead of the front toe at the start apex (on the u1
//! limit cycle), plan with A* and verify the plan in closed loop, both open
//! loop (the paper's way: plan once) and replanning at the apexes.

use crate::mesh::samples::GOAL_CHECK;
use canid_firmware::capacity::PlannerCapacity;
use canid_firmware::planner::{GapTask, MAX_GAPS};
use canid_firmware::FirmwareConfig;
use canid_firmware::{NavigatorPolicy, PlanMode, ReplanRecovery};
use canid_firmware_host::{navigator_with, plan_with};
use canid_host_sim::closed_loop::{ClosedLoop, StepRecord};
use canid_host_sim::plant_spec::PlantSpec;
use canid_plant::model::split;
use canid_plant::{ApexState, Gap, Leg, Model, Terrain};
use canid_shared::mesh_table::MeshTable;
use canid_shared::random::Random;
use canid_shared::{ControllerId, ModelParams};
use indicatif::ParallelProgressIterator;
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
    /// For a run that fell (a failure other than not passing in time):
    /// whether its rear hip had already passed the last gap's far edge at an
    /// apex. `None` for runs that did not fall, and in the 4-DOF sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fell_after_gap: Option<bool>,
    /// The controller of each step, in order, space separated (`NAME*N`
    /// for N steps of the same one); when the run fell, the last is the
    /// one the firmware had reported when it fell. `None` in the 4-DOF
    /// sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controllers: Option<String>,
    /// For a run that crossed: whether its last apexes were back at the
    /// limit cycle, each of the last [`GOAL_CHECK`]`.back_steps` within
    /// [`GOAL_CHECK`]`.back_radius` d_thr of the table's limit-cycle node
    /// (as a verified goal must be); false when u1 bounds on in its
    /// irregular regime instead. `None` for runs that did not cross, and
    /// in the 4-DOF sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub back_on_limit_cycle: Option<bool>,
}

/// The controllers of a run's steps as [`Verification::controllers`]
/// writes them: `u1*3 rl-5 f+2 u1*20`.
pub fn controller_sequence(controllers: &[ControllerId]) -> String {
    controllers
        .chunk_by(|a, b| a == b)
        .map(|run| match run.len() {
            1 => run[0].name().to_string(),
            n => format!("{}*{n}", run[0].name()),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// One sweep case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepCase {
    /// Gap near edge ahead of the front toe at the start, m.
    pub x_near: f64,
    /// Gap width, m.
    pub w_gap: f64,
    /// A second gap, [x_near, width] as the first (off-grid two-gap cases).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_gap: Option<[f64; 2]>,
    /// A* found a plan (the first search, or the policy's fallback).
    pub planned: bool,
    /// The first plan came from the policy's fallback planner (written
    /// only when true).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub planned_by_fallback: bool,
    /// The first plan crosses the first of two gaps only: no search
    /// crossed both (written only when true).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub planned_first_gap_only: bool,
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
    /// Replanning at the apexes.
    pub replan: Option<Verification>,
}

/// Least distance of the touchdowns (their x, m) to any gap edge, m.
pub(crate) fn edge_distance(touchdowns: impl Iterator<Item = f64>, gaps: &[Gap]) -> f64 {
    let mut d = f64::INFINITY;
    for x in touchdowns {
        for g in gaps {
            d = d.min((x - g.start).abs()).min((x - g.end()).abs());
        }
    }
    d
}

/// Steps run after the rear hip has passed the far edge: a case counts as
/// crossed only when the robot keeps bounding this long.
pub const STEPS_AFTER_GAP: usize = 20;

/// The most steps a verification runs.
pub const MAX_STEPS: usize = 60;

/// How a sweep plans: the navigator's policy (the first plan uses its
/// planner rules) and the planner's capacity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPlanner {
    /// The navigators' policy.
    pub policy: NavigatorPolicy,
    /// The planner's search capacity (the host's or the board's).
    pub capacity: PlannerCapacity,
    /// The firmware the runs use (the plain one, or one under the apex
    /// feedback).
    pub firmware: FirmwareConfig,
}

/// In which modes the navigators steer back to a goal through the mesh
/// after the gap ([`NavigatorPolicy::recover_replan`],
/// [`NavigatorPolicy::recover_open_loop`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Recovery {
    /// As the policy has it (the default policy: in both modes once the
    /// plan has run out; the paper's: replanning only, at every apex).
    #[default]
    Policy,
    /// In neither mode.
    None,
    /// In open loop only (once its plan has run out).
    OpenLoop,
    /// In replanning only, at every apex after the gap.
    Replan,
    /// In both modes, replanning at every apex after the gap.
    Both,
}

impl Recovery {
    /// `policy` with this choice of recovery.
    pub fn apply(self, policy: NavigatorPolicy) -> NavigatorPolicy {
        let (recover_replan, recover_open_loop) = match self {
            Recovery::Policy => (policy.recover_replan, policy.recover_open_loop),
            Recovery::None => (ReplanRecovery::Off, false),
            Recovery::OpenLoop => (ReplanRecovery::Off, true),
            Recovery::Replan => (ReplanRecovery::AtEveryApex, false),
            Recovery::Both => (ReplanRecovery::AtEveryApex, true),
        };
        NavigatorPolicy {
            recover_replan,
            recover_open_loop,
            ..policy
        }
    }
}

impl SweepPlanner {
    /// The paper's planner (`paper`) or the risk-aware default, steering
    /// back to a goal after the gap as `recovery` says, with `capacity`.
    pub fn new(paper: bool, recovery: Recovery, capacity: PlannerCapacity) -> SweepPlanner {
        let policy = if paper {
            NavigatorPolicy::paper()
        } else {
            NavigatorPolicy::default()
        };
        SweepPlanner {
            policy: recovery.apply(policy),
            capacity,
            firmware: FirmwareConfig::default(),
        }
    }
}

fn verify(
    table: MeshTable<'static>,
    start: &ApexState,
    terrain: &Terrain,
    far: f64,
    mode: PlanMode,
    planner: &SweepPlanner,
) -> Verification {
    verify_logged(table, start, terrain, far, mode, planner, false).0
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
/// last gap's far edge); with `log`, also the run itself, every tick logged.
pub fn verify_logged(
    table: MeshTable<'static>,
    start: &ApexState,
    terrain: &Terrain,
    far: f64,
    mode: PlanMode,
    planner: &SweepPlanner,
    log: bool,
) -> (Verification, Option<VerifiedRun>) {
    verify_on_plant(
        table,
        start,
        terrain,
        far,
        mode,
        planner,
        &PlantSpec::default(),
        log,
    )
}

/// [`verify_logged`] on a robot unlike the firmware's model: `plant`'s
/// parameters, floor, latency, noise and motors (the firmware keeps its
/// nominal model). The default plant is the sweep's own run, bit for bit.
#[allow(clippy::too_many_arguments)]
pub fn verify_on_plant(
    table: MeshTable<'static>,
    start: &ApexState,
    terrain: &Terrain,
    far: f64,
    mode: PlanMode,
    planner: &SweepPlanner,
    plant: &PlantSpec,
    log: bool,
) -> (Verification, Option<VerifiedRun>) {
    // The limit cycle in the table's metric, to tell a return to it from
    // u1's irregular regime.
    let limit_cycle = table.scaled_state(table.header().limit_cycle_node as usize);
    let d_thr = f64::from(table.header().distance_threshold);
    let off_limit_cycle = move |end: &canid_plant::State| {
        let a = ApexState::from_state(end).to_vector().map(|v| v as f32);
        let z = table.scale(&a);
        let d2: f64 = z
            .iter()
            .zip(&limit_cycle)
            .map(|(p, q)| f64::from(p - q).powi(2))
            .sum();
        d2.sqrt() / d_thr
    };
    let navigator = navigator_with(table, planner.policy, mode, planner.capacity);
    let config = plant.sim_config();
    let mut cl = ClosedLoop::new(
        Model::new(plant.params),
        terrain.clone(),
        config,
        &planner.firmware,
        start,
        ControllerId::PRIMARY,
    )
    .with_effects(plant.effects.clone())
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
    let mut controllers = Vec::new();
    // The distances (in d_thr) of the last apexes from the limit cycle.
    let mut last_distances = std::collections::VecDeque::new();
    while steps < MAX_STEPS {
        match cl.run_step() {
            Ok(step) => {
                steps += 1;
                controllers.push(step.controller);
                last_distances.push_back(off_limit_cycle(&step.end));
                if last_distances.len() > GOAL_CHECK.back_steps {
                    last_distances.pop_front();
                }
                let touchdowns = step.footholds.iter().map(|f| f.position[0]);
                clearance = clearance.min(edge_distance(touchdowns, &gaps));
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
                clearance = clearance.min(edge_distance(touchdowns.map(|e| e.position[0]), &gaps));
                failure = Some(e.to_string());
                controllers.push(cl.reported_controller());
                break;
            }
        }
    }
    let run = log.then(|| VerifiedRun {
        closed_loop: cl,
        steps: records,
        fell: failure.clone(),
    });
    let fell_after_gap = failure.is_some().then_some(after > 0);
    let success = failure.is_none() && after >= STEPS_AFTER_GAP;
    let verification = Verification {
        success,
        failure: failure.or_else(|| {
            (after < STEPS_AFTER_GAP).then(|| {
                format!("did not pass the gap and {STEPS_AFTER_GAP} more steps in {MAX_STEPS}")
            })
        }),
        min_clearance_m: clearance.is_finite().then_some(clearance),
        steps,
        fell_after_gap,
        controllers: Some(controller_sequence(&controllers)),
        back_on_limit_cycle: success
            .then(|| last_distances.iter().all(|d| *d <= GOAL_CHECK.back_radius)),
    };
    (verification, run)
}

/// A case's ground: the first gap's near and far edges (merged with any
/// gap it touches), the last gap's far edge, and the terrain (flat without
/// gaps), m.
pub fn case_ground(start: &ApexState, gaps: &[(f64, f64)]) -> (f64, f64, f64, Terrain) {
    let model = Model::new(ModelParams::CANID);
    let x = start.to_state(0.0);
    let front_toe = model.toe_position(Leg::Front, &split(&x).0)[0];
    let near = front_toe + gaps.first().map_or(0.0, |g| g.0);
    let terrain = Terrain::with_gaps(
        gaps.iter()
            .filter(|g| g.1 > 0.0)
            .map(|&(x_near, width)| Gap {
                start: front_toe + x_near,
                width,
            })
            .collect(),
    );
    let (near, first_far) = terrain
        .gaps()
        .first()
        .map_or((near, near), |g| (g.start, g.end()));
    let far = terrain.gaps().last().map_or(near, |g| g.end());
    (near, first_far, far, terrain)
}

/// The gaps of one case: (x_near, width) each, x_near ahead of the front toe
/// at the start apex, m.
pub type CaseGaps = Vec<(f64, f64)>;

/// Runs one case: the first A* plans across the first gap and the one after
/// it (what the terrain sensor shows at the start); the closed-loop
/// runs meet every gap and must pass the last one.
pub fn run_case(
    table: MeshTable<'static>,
    start: &ApexState,
    gaps: &[(f64, f64)],
    planner: &SweepPlanner,
) -> SweepCase {
    let (x_near, w_gap) = gaps.first().copied().unwrap_or((0.0, 0.0));
    let (near, first_far, far, terrain) = case_ground(start, gaps);
    // What the terrain sensor shows at the start: the first gap and the
    // one after it.
    let gap = terrain.gaps().iter().skip(1).take(MAX_GAPS - 1).fold(
        GapTask::new(near as f32, first_far as f32),
        |task, g| {
            task.then(canid_firmware::gap_task::Gap {
                near_edge: g.start as f32,
                far_edge: g.end() as f32,
            })
        },
    );
    let (start_node, _) = table.nearest(&start.to_vector().map(|v| v as f32));
    let t0 = std::time::Instant::now();
    let found = plan_with(planner.capacity, &table, start_node, &gap, &planner.policy);
    let planned_by_fallback = found.as_ref().is_ok_and(|f| f.by_fallback);
    let planned_first_gap_only = found.as_ref().is_ok_and(|f| f.first_gap_only);
    let plan = found.map(|f| f.plan);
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
        planned.then(|| verify(table, start, &terrain, far, PlanMode::OpenLoop, planner));
    let replan = Some(verify(
        table,
        start,
        &terrain,
        far,
        PlanMode::Replan,
        planner,
    ));
    SweepCase {
        x_near,
        w_gap,
        second_gap: gaps.get(1).map(|g| [g.0, g.1]),
        planned,
        planned_by_fallback,
        planned_first_gap_only,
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
pub fn grid(step: f64) -> Vec<CaseGaps> {
    let nx = (2.8 / step).round() as usize;
    let nw = (0.7 / step).round() as usize;
    let mut cases = Vec::new();
    for i in 0..=nx {
        for j in 1..=nw {
            cases.push(vec![(
                (i as f64 * step * 1e6).round() / 1e6,
                (j as f64 * step * 1e6).round() / 1e6,
            )]);
        }
    }
    cases
}

/// Runs the sweep in parallel; results in grid order.
pub fn run_sweep(
    table: MeshTable<'static>,
    start: &ApexState,
    cases: &[CaseGaps],
    planner: &SweepPlanner,
) -> Vec<SweepCase> {
    run_sweep_with_progress(
        table,
        start,
        cases,
        planner,
        &indicatif::ProgressBar::hidden(),
    )
}

/// [`run_sweep`], counting the cases on `progress` (its length set to
/// their number): the same results.
pub fn run_sweep_with_progress(
    table: MeshTable<'static>,
    start: &ApexState,
    cases: &[CaseGaps],
    planner: &SweepPlanner,
    progress: &indicatif::ProgressBar,
) -> Vec<SweepCase> {
    progress.set_length(cases.len() as u64);
    cases
        .par_iter()
        .progress_with(progress.clone())
        .map(|gaps| run_case(table, start, gaps, planner))
        .collect()
}

/// The committed seed of the off-grid set.
pub const OFF_GRID_SEED: u64 = 20_261_214;

/// An off-grid set of cases, reproducible from `seed`: `singles` gaps of
/// width 0.03-0.30 m with x_near 0.5-2.2 m (where the paper crosses
/// "consistently"), then `doubles` cases of two such gaps, the first
/// 0.5-1.5 m ahead and the second 0.6-1.5 m beyond its far edge. Values
/// in whole millimetres, so the JSON is exact.
pub fn off_grid(seed: u64, singles: usize, doubles: usize) -> Vec<CaseGaps> {
    // The project's one generator (canid_shared::random): the set never
    // depends on a crate's version.
    let mut draws = Random::new(seed);
    let mut uniform = |low: f64, high: f64| (draws.uniform(low, high) * 1000.0).round() / 1000.0;
    let mut cases = Vec::with_capacity(singles + doubles);
    for _ in 0..singles {
        let x = uniform(0.5, 2.2);
        cases.push(vec![(x, uniform(0.03, 0.30))]);
    }
    for _ in 0..doubles {
        let (x, w) = (uniform(0.5, 1.5), uniform(0.03, 0.30));
        let beyond = uniform(0.6, 1.5);
        let w2 = uniform(0.03, 0.30);
        cases.push(vec![
            (x, w),
            (((x + w + beyond) * 1000.0).round() / 1000.0, w2),
        ]);
    }
    cases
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_controller_sequence_counts_repeats() {
        let id = |i| ControllerId::new(i).expect("an id");
        let (u1, rl_minus) = (ControllerId::PRIMARY, id(2));
        assert_eq!(controller_sequence(&[]), "");
        assert_eq!(
            controller_sequence(&[u1, u1, rl_minus, u1, u1, u1]),
            format!("u1*2 {} u1*3", rl_minus.name())
        );
    }

    #[test]
    fn the_off_grid_set_is_reproducible_and_in_its_ranges() {
        let a = off_grid(OFF_GRID_SEED, 50, 20);
        assert_eq!(a, off_grid(OFF_GRID_SEED, 50, 20));
        assert_ne!(a, off_grid(OFF_GRID_SEED + 1, 50, 20));
        assert_eq!(a.len(), 70);
        for case in &a[..50] {
            assert_eq!(case.len(), 1);
            assert!((0.5..=2.2).contains(&case[0].0) && (0.03..=0.30).contains(&case[0].1));
        }
        for case in &a[50..] {
            let [(x, w), (x2, w2)] = case[..] else {
                panic!("two gaps: {case:?}")
            };
            assert!((0.5..=1.5).contains(&x) && (0.03..=0.30).contains(&w2));
            assert!(x2 - (x + w) >= 0.6 - 1e-9 && x2 - (x + w) <= 1.5 + 1e-9);
        }
    }

    /// A case at (`x_near`, `w_gap`) that `planned` (the test's success).
    fn case(x_near: f64, w_gap: f64, planned: bool) -> SweepCase {
        SweepCase {
            x_near,
            w_gap,
            second_gap: None,
            planned,
            planned_by_fallback: false,
            planned_first_gap_only: false,
            plan_length: 0,
            predicted_min_clearance_m: None,
            no_plan_reason: None,
            astar_s: 0.0,
            astar_expanded: 0,
            open_loop: None,
            replan: None,
        }
    }

    #[test]
    fn the_guaranteed_width_is_the_widest_that_every_case_from_the_lookahead_crosses() {
        // x_near 0, 0.5, 1, 1.5 m, w_gap 0.1-0.4 m, widest first (the
        // function sorts), failing at (0, 0.1), (0.5, 0.3) and (1, 0.4).
        let fails = [(0.0, 0.1), (0.5, 0.3), (1.0, 0.4)];
        let mut cases = Vec::new();
        for w in [0.4, 0.3, 0.2, 0.1] {
            for x in [1.5, 0.0, 1.0, 0.5] {
                cases.push(case(x, w, !fails.contains(&(x, w))));
            }
        }
        // From 0 m the narrowest fails; from 0.5 m every case from 0.5 m
        // on crosses up to 0.2 m, from 1 m up to 0.3 m, from 1.5 m all.
        assert_eq!(
            guaranteed_width(&cases, |c| c.planned),
            vec![(0.0, 0.0), (0.5, 0.2), (1.0, 0.3), (1.5, 0.4)]
        );
        // Every case crosses: the widest from every lookahead; none: 0.
        assert_eq!(
            guaranteed_width(&cases, |_| true),
            vec![(0.0, 0.4), (0.5, 0.4), (1.0, 0.4), (1.5, 0.4)]
        );
        assert!(guaranteed_width(&cases, |_| false)
            .iter()
            .all(|&(_, w)| w == 0.0));
        // A width missing at one lookahead is guaranteed where every case
        // up to it crossed.
        let sparse = vec![
            case(0.5, 0.1, true),
            case(1.0, 0.2, true),
            case(1.0, 0.3, false),
        ];
        assert_eq!(
            guaranteed_width(&sparse, |c| c.planned),
            vec![(0.5, 0.2), (1.0, 0.2)]
        );
    }
}
