//! The one A* over a graph that is not a mesh table: the 4-DOF costs of
//! eqs. (10-13) and the goal of Sec. III-C on a small synthetic graph.

#![allow(clippy::expect_used, clippy::panic)]

use canid_firmware::planner::{GapTask, Goal, NoPlan, Planner, PlannerConfig};
use canid_firmware::PlanGraph;
use canid_shared::mesh_table::{FailureCode, Successor, Transition};

/// One node; controller u steps the hip by 0.5 m with the rear toe landing
/// `rear[u]` and the front toe `rear[u] + 0.3` m ahead of the start hip;
/// controller 2 falls.
struct Line {
    rear: [f32; 3],
}

impl PlanGraph for Line {
    type Controller = u8;
    fn node_count(&self) -> usize {
        1
    }
    fn controller_count(&self) -> usize {
        3
    }
    fn transition(&self, _: usize, u: usize) -> Transition {
        Transition {
            successor: if u == 2 {
                Successor::Failed(FailureCode::BodyOnGround)
            } else {
                Successor::Node(0)
            },
            hip_advance: 0.5,
            rear_foothold: Some(self.rear[u]),
            front_foothold: Some(self.rear[u] + 0.3),
            rear_last_foothold: None,
            front_last_foothold: None,
            failed_samples: 0,
            rear_spread: 0.0,
            front_spread: 0.0,
            hip_spread: 0.0,
        }
    }
    fn risk(&self, _: &Transition) -> f32 {
        0.0
    }
    fn distance2(&self, _: usize, _: usize) -> f32 {
        0.0
    }
    fn limit_cycle_node(&self) -> usize {
        0
    }
    fn distance_threshold(&self) -> f32 {
        1.0
    }
    fn mean_hip_advance(&self) -> f32 {
        0.5
    }
    fn is_goal(&self, _: usize) -> bool {
        true
    }
    fn controller(&self, index: usize) -> u8 {
        index as u8
    }
}

#[test]
fn the_four_dof_costs_keep_the_toes_clear_and_end_with_both_across() {
    let graph = Line {
        rear: [0.1, 0.2, 0.0],
    };
    let mut planner: Planner<1024> = Planner::new();
    let config = PlannerConfig::four_dof();
    // Footholds of u0 from hip h: h + 0.1 and h + 0.4; of u1: h + 0.2, h + 0.5.
    let gap = GapTask::new(1.05, 1.15);
    let plan = planner.plan(&graph, 0, &gap, &config).expect("a plan");
    for s in &plan.steps {
        for f in s.footholds.iter().flatten() {
            assert!(*f < gap.near_edge() || *f >= gap.far_edge(), "{plan:?}");
        }
    }
    let last = plan.steps.last().expect("steps");
    assert!(last.footholds[0].expect("rear") >= gap.far_edge());
    assert!(plan.min_clearance > 0.0);
    // Eq. (13) sums 1 / clearance: a plan's cost is at least its steps'.
    assert!(plan.cost >= plan.steps.len() as f32 / 0.5);
    // A gap no toe sequence clears: every footfall of either controller
    // lands in [h + 0.1, h + 0.5] for h = 0, 0.5, ...: a 0.6 m gap catches one.
    let wide = GapTask::new(1.0, 1.6);
    assert_eq!(
        planner.plan(&graph, 0, &wide, &config),
        Err(NoPlan::Infeasible)
    );
    assert_eq!(config.goal, Goal::Crossed);
}
