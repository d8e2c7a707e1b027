//! The 4-DOF gap sweep of paper Sec. III-D (Fig. 5): from the nominal bound
//! (the L+0 fixed point, node 0 of the mesh), gaps of width `w_gap` whose
//! near edge lies `x_near` ahead of the front toe. The firmware's A*
//! ([`canid_firmware::Planner`]) plans over the 4-DOF mesh
//! ([`FourDofGraph`]) with the costs of eqs. (10-13), and every plan is run
//! open loop in the 4-DOF simulation, then [`STEPS_AFTER_PLAN`] steps of
//! the nominal controller (the "default bounding gait").

use super::mesh::FourDofMap;
use super::model::{split, BodyPoint, Leg};
use super::section::{from_section, Section, SECTION_DIM};
use super::simulation::Simulator;
use crate::mesh::{scaled, Mesh};
use crate::sweep::{SweepCase, Verification};
use canid_firmware::planner::GapTask;
use canid_firmware::{PlanGraph, Planner, PlannerConfig};
use canid_plant::{Gap, Terrain};
use canid_shared::mesh_table::{Successor, Transition};
use indicatif::ParallelProgressIterator;
use rayon::prelude::*;

/// Search nodes the planner has room for (the most its u16 indices allow).
pub const SEARCH_NODES: usize = 32_768;

/// Nominal steps run after a plan: a case counts as crossed only when the
/// robot keeps bounding this long.
pub const STEPS_AFTER_PLAN: usize = 5;

/// The 4-DOF mesh as the planner's graph: node 0 is the nominal fixed
/// point, controllers are named by their index in `controllers.json`.
///
/// Its goal nodes ([`PlanGraph::is_goal`], which [`Goal::Crossed`] asks
/// for besides the toes being across) are those from which the mesh
/// predicts [`STEPS_AFTER_PLAN`] steps of the nominal controller without a
/// failure: a plan must end where the robot can go on bounding (the paper
/// builds "only the reachable nodes ... where no failure of the system
/// \[was\] observed", Sec. III-C). Without this rule most plans ended on
/// nodes whose every transition fails.
///
/// [`Goal::Crossed`]: canid_firmware::Goal::Crossed
#[derive(Debug, Clone)]
pub struct FourDofGraph {
    mesh: Mesh<SECTION_DIM>,
    scaled: Vec<[f32; SECTION_DIM]>,
    mean_hip_advance: f32,
    goal: Vec<bool>,
}

impl FourDofGraph {
    /// The graph of `mesh`, `nominal` the nominal controller's index.
    pub fn new(mesh: Mesh<SECTION_DIM>, nominal: usize) -> FourDofGraph {
        let scaled = (0..mesh.nodes.len())
            .map(|i| scaled(&mesh.nodes[i], &mesh.mean, &mesh.sigma).map(|v| v as f32))
            .collect();
        let mean_hip_advance = mesh.mean_hip_advance() as f32;
        let c = mesh.controller_count;
        let goal = (0..mesh.nodes.len())
            .map(|i| {
                let mut node = i;
                (0..STEPS_AFTER_PLAN).all(|_| {
                    match mesh
                        .transitions
                        .get(node * c + nominal)
                        .map(|t| t.successor)
                    {
                        Some(Successor::Node(next)) => {
                            node = next as usize;
                            true
                        }
                        _ => false,
                    }
                })
            })
            .collect();
        FourDofGraph {
            mesh,
            scaled,
            mean_hip_advance,
            goal,
        }
    }

    /// Goal nodes.
    pub fn goal_count(&self) -> usize {
        self.goal.iter().filter(|&&g| g).count()
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh<SECTION_DIM> {
        &self.mesh
    }
}

impl PlanGraph for FourDofGraph {
    type Controller = u8;

    fn node_count(&self) -> usize {
        self.mesh.nodes.len()
    }
    fn controller_count(&self) -> usize {
        self.mesh.controller_count
    }
    fn transition(&self, node: usize, controller: usize) -> Transition {
        self.mesh.transitions[node * self.mesh.controller_count + controller]
    }
    fn risk(&self, _: &Transition) -> f32 {
        // The 4-DOF mesh is the paper's: one start per transition.
        0.0
    }
    fn distance2(&self, a: usize, b: usize) -> f32 {
        self.scaled[a]
            .iter()
            .zip(&self.scaled[b])
            .map(|(x, y)| (x - y) * (x - y))
            .sum()
    }
    fn limit_cycle_node(&self) -> usize {
        0
    }
    fn distance_threshold(&self) -> f32 {
        self.mesh.distance_threshold as f32
    }
    fn mean_hip_advance(&self) -> f32 {
        self.mean_hip_advance
    }
    fn is_goal(&self, node: usize) -> bool {
        self.goal.get(node).copied().unwrap_or(false)
    }
    fn controller(&self, index: usize) -> u8 {
        index as u8
    }
}

/// The Fig. 5 grid: x_near 0 to 2.8 m every `x_step`, w_gap `w_step` to
/// `w_max` every `w_step` (values rounded to the micrometre).
pub fn grid(x_step: f64, w_step: f64, w_max: f64) -> Vec<(f64, f64)> {
    let nx = (2.8 / x_step).round() as usize;
    let nw = (w_max / w_step).round() as usize;
    let round = |v: f64| (v * 1e6).round() / 1e6;
    (0..=nx)
        .flat_map(|i| (1..=nw).map(move |j| (round(i as f64 * x_step), round(j as f64 * w_step))))
        .collect()
}

/// Where the front toe is at the start apex `s` (rear hip at x = 0) under
/// the nominal controller's touchdown angle, m.
fn front_toe(map: &FourDofMap, nominal: usize, s: &Section) -> f64 {
    let (z, _) = split(&from_section(s, 0.0));
    let hip = map.map.model.position(BodyPoint::FrontHip, &z);
    let angle = map.controllers[nominal].u.front_touchdown;
    hip[0] + map.map.model.params.rest_length(Leg::Front) * angle.cos()
}

/// Runs `plan` from `start` over `terrain`, then the nominal controller.
fn verify(
    map: &FourDofMap,
    nominal: usize,
    start: &Section,
    terrain: Terrain,
    plan: &[u8],
) -> Verification {
    let gaps = terrain.gaps().to_vec();
    let controller = |i: usize| map.controllers[i].u;
    let first = plan.first().map_or(nominal, |&u| u as usize);
    let mut sim = Simulator::at_apex(
        map.map.model,
        map.map.servo,
        controller(first),
        terrain,
        map.map.config,
        from_section(start, 0.0),
    );
    let sequence = plan
        .iter()
        .map(|&u| u as usize)
        .chain(std::iter::repeat_n(nominal, STEPS_AFTER_PLAN));
    let mut failure = None;
    let mut steps = 0;
    let mut clearance = f64::INFINITY;
    for u in sequence {
        sim.touchdowns.clear();
        let result = sim.step(controller(u));
        for t in &sim.touchdowns {
            for g in &gaps {
                clearance = clearance
                    .min((t.x - g.start).abs())
                    .min((t.x - g.end()).abs());
            }
        }
        match result {
            Ok(_) => steps += 1,
            Err(f) => {
                failure = Some(f.to_string());
                break;
            }
        }
    }
    let far = gaps.last().map_or(0.0, |g| g.end());
    let past = sim.state.x[0] > far;
    Verification {
        success: failure.is_none() && past,
        failure: failure.or_else(|| (!past).then(|| "did not pass the gap".to_string())),
        min_clearance_m: clearance.is_finite().then_some(clearance),
        steps,
        fell_after_gap: None,
        controllers: None,
        back_on_limit_cycle: None,
    }
}

/// One case: plan from node 0 across the gap, verify the plan.
pub fn run_case(
    map: &FourDofMap,
    graph: &FourDofGraph,
    config: &PlannerConfig,
    x_near: f64,
    w_gap: f64,
) -> Result<SweepCase, crate::MeshToolError> {
    let nominal = map.nominal_index()?;
    let start = graph.mesh().nodes[0];
    let near = front_toe(map, nominal, &start) + x_near;
    let terrain = Terrain::with_gaps(vec![Gap {
        start: near,
        width: w_gap,
    }]);
    let gap = GapTask::new(near as f32, (near + w_gap) as f32);
    let mut search: Box<Planner<SEARCH_NODES>> = Box::new(Planner::new());
    let t0 = std::time::Instant::now();
    let plan = search.plan(graph, 0, &gap, config);
    let astar_s = t0.elapsed().as_secs_f64();
    Ok(match plan {
        Ok(p) => {
            let controllers: Vec<u8> = p.steps.iter().map(|s| s.controller).collect();
            SweepCase {
                planned_by_fallback: false,
                planned_first_gap_only: false,
                x_near,
                w_gap,
                second_gap: None,
                planned: true,
                plan_length: p.steps.len(),
                predicted_min_clearance_m: p
                    .min_clearance
                    .is_finite()
                    .then_some(p.min_clearance as f64),
                no_plan_reason: None,
                astar_s,
                astar_expanded: p.expanded,
                open_loop: Some(verify(map, nominal, &start, terrain, &controllers)),
                replan: None,
            }
        }
        Err(e) => SweepCase {
            planned_by_fallback: false,
            planned_first_gap_only: false,
            x_near,
            w_gap,
            second_gap: None,
            planned: false,
            plan_length: 0,
            predicted_min_clearance_m: None,
            no_plan_reason: Some(e.to_string()),
            astar_s,
            astar_expanded: 0,
            open_loop: None,
            replan: None,
        },
    })
}

/// The sweep over `cases` (x_near, w_gap), in parallel, results in order.
pub fn run_sweep(
    map: &FourDofMap,
    graph: &FourDofGraph,
    config: &PlannerConfig,
    cases: &[(f64, f64)],
) -> Result<Vec<SweepCase>, crate::MeshToolError> {
    run_sweep_with_progress(map, graph, config, cases, &indicatif::ProgressBar::hidden())
}

/// [`run_sweep`], counting the cases on `progress` (its length set to
/// their number): the same results.
pub fn run_sweep_with_progress(
    map: &FourDofMap,
    graph: &FourDofGraph,
    config: &PlannerConfig,
    cases: &[(f64, f64)],
    progress: &indicatif::ProgressBar,
) -> Result<Vec<SweepCase>, crate::MeshToolError> {
    progress.set_length(cases.len() as u64);
    cases
        .par_iter()
        .progress_with(progress.clone())
        .map(|&(x, w)| run_case(map, graph, config, x, w))
        .collect()
}
