//! The A* planner against an independent search (the `pathfinding` crate's
//! Dijkstra) on small hand-made meshes: with an admissible, consistent
//! heuristic (beta = 0, mu_dx = the largest advance) both find the same
//! optimal cost. Advances and footholds are multiples of 1/8 m, exact in the
//! table's millimetres and in f32, so both searches see the same states.

use canid_firmware::planner::{GapTask, NoPlan, Planner, PlannerConfig};
use canid_shared::mesh_table::{
    encode, FailureCode, MeshTable, Successor, TableContents, Transition, STATE_DIM,
};

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

/// Controllers the random meshes use; a table always has seven, the rest
/// of each node's transitions fail.
const CONTROLLERS: usize = 3;
const EIGHTH: f32 = 0.125;

fn random_mesh(seed: u64, nodes: usize) -> TableContents {
    let mut r = Lcg(seed);
    let states: Vec<[f64; STATE_DIM]> = (0..nodes)
        .map(|i| core::array::from_fn(|_| if i == 0 { 0.0 } else { (r.next() - 0.5) * 4.0 }))
        .collect();
    let mut transitions = Vec::new();
    for _ in 0..nodes {
        for _ in 0..CONTROLLERS {
            let successor = if r.next() < 0.15 {
                Successor::Failed(FailureCode::PitchLimit)
            } else {
                Successor::Node(r.pick(nodes) as u16)
            };
            transitions.push(Transition {
                successor,
                hip_advance: EIGHTH * (2 + r.pick(4)) as f32,
                rear_foothold: Some(EIGHTH * (1 + r.pick(2)) as f32),
                front_foothold: Some(EIGHTH * (3 + r.pick(3)) as f32),
            });
        }
        for _ in CONTROLLERS..7 {
            transitions.push(Transition {
                successor: Successor::Failed(FailureCode::NoApex),
                hip_advance: 0.0,
                rear_foothold: None,
                front_foothold: None,
            });
        }
    }
    TableContents {
        nodes: states,
        transitions,
        controller_count: 7,
        limit_cycle_node: 0,
        distance_threshold: 0.5,
        mean_hip_advance: 0.45,
        state_mean: [0.0; STATE_DIM],
        sigma: [1.0; STATE_DIM],
    }
}

/// The same problem searched by pathfinding's Dijkstra over (node, hip in
/// eighths), costs in integer micro-units.
fn reference_cost(t: &MeshTable<'_>, gap: &GapTask, alpha: f64) -> Option<f64> {
    let goal_z = t.scaled_state(0);
    let is_goal = |&(node, hip8, _): &(u16, i32, u8)| {
        let z = t.scaled_state(node as usize);
        let d2: f32 = z.iter().zip(goal_z).map(|(a, b)| (a - b) * (a - b)).sum();
        hip8 as f32 * EIGHTH >= gap.far_edge && d2 <= 0.25
    };
    let successors = |&(node, hip8, steps): &(u16, i32, u8)| {
        let mut out = Vec::new();
        // The planner's step limit bounds this search too.
        if steps >= 32 {
            return out;
        }
        let hip = hip8 as f64 / 8.0;
        for u in 0..t.controller_count() {
            let tr = t.transition(node as usize, u);
            let Successor::Node(next) = tr.successor else {
                continue;
            };
            let feet: Vec<f64> = [tr.rear_foothold, tr.front_foothold]
                .iter()
                .flatten()
                .map(|x| hip + *x as f64)
                .collect();
            if feet
                .iter()
                .any(|x| *x >= gap.near_edge as f64 && *x < gap.far_edge as f64)
            {
                continue;
            }
            let dx = feet
                .iter()
                .map(|x| {
                    (x - gap.near_edge as f64)
                        .abs()
                        .min((x - gap.far_edge as f64).abs())
                })
                .fold(f64::INFINITY, f64::min)
                .max(1e-3);
            let cost = 1.0 + alpha / dx;
            let adv8 = (tr.hip_advance as f64 * 8.0).round() as i32;
            out.push(((next, hip8 + adv8, steps + 1), (cost * 1e6).round() as u64));
        }
        out
    };
    pathfinding::prelude::dijkstra(&(0u16, 0i32, 0u8), successors, is_goal)
        .map(|(_, c)| c as f64 / 1e6)
}

#[test]
fn a_star_finds_the_same_optimum_as_an_independent_dijkstra() {
    let mut planner: Box<Planner<16384>> = Box::new(Planner::new());
    let mut compared = 0;
    let mut infeasible = 0;
    for seed in 1..=40u64 {
        let bytes = encode(&random_mesh(seed, 12)).expect("encodes");
        let table = MeshTable::parse(&bytes).expect("parses");
        let mut r = Lcg(seed * 977);
        let near = 0.5 + 1.5 * r.next() as f32;
        // An odd number of sixteenths: never on the 1/8 grid of the footholds.
        let near = (2.0 * (near * 8.0).floor() + 1.0) / 16.0;
        let width = EIGHTH * (1 + r.pick(4)) as f32;
        let gap = GapTask {
            near_edge: near,
            far_edge: near + width,
        };
        let config = PlannerConfig {
            alpha: 1.0,
            beta: 0.0,
            mean_advance: Some(0.625),
            max_steps: 32,
            goal_radius: Some(0.5),
        };
        let ours = planner.plan(&table, 0, &gap, &config);
        let theirs = reference_cost(&table, &gap, 1.0);
        match (ours, theirs) {
            (Ok(plan), Some(cost)) => {
                assert!(
                    (plan.cost as f64 - cost).abs() < 1e-3 * cost,
                    "seed {seed}: {} vs {cost}",
                    plan.cost
                );
                // The plan is consistent with the table: replay it.
                let mut hip = 0.0;
                let mut node = 0usize;
                for s in &plan.steps {
                    let t = table.transition(node, s.controller.index());
                    let Successor::Node(next) = t.successor else {
                        panic!("plan through a failure")
                    };
                    hip += t.hip_advance;
                    node = next as usize;
                    assert_eq!(s.hip_after, hip);
                }
                assert!(hip >= gap.far_edge && plan.min_clearance > 0.0);
                compared += 1;
            }
            (Err(NoPlan::Infeasible), None) => infeasible += 1,
            (o, t) => panic!("seed {seed}: planner {o:?}, reference {t:?}"),
        }
    }
    assert!(
        compared >= 20,
        "only {compared} feasible cases ({infeasible} infeasible)"
    );
}

#[test]
fn bounded_memory_runs_out_cleanly() {
    let bytes = encode(&random_mesh(7, 24)).expect("encodes");
    let table = MeshTable::parse(&bytes).expect("parses");
    let gap = GapTask {
        near_edge: 1.0625,
        far_edge: 1.5,
    };
    let mut tiny: Planner<4> = Planner::new();
    assert_eq!(
        tiny.plan(&table, 0, &gap, &PlannerConfig::default()).err(),
        Some(NoPlan::SearchMemoryExhausted)
    );
    assert_eq!(
        tiny.plan(&table, 99, &gap, &PlannerConfig::default()).err(),
        Some(NoPlan::BadStart)
    );
}
