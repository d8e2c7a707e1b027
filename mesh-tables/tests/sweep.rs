//! The sweep's verification tells a fall after the gap from one at it.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::capacity::PlannerCapacity;
use canid_firmware::PlanMode;
use canid_host_sim::{cycles, files::load_table};
use canid_mesh_tables::sweep::{case_ground, verify_logged, Recovery, SweepPlanner, Verification};

fn verify(mode: PlanMode, x_near: f64, width: f64) -> Verification {
    verify_with(Recovery::Policy, mode, x_near, width)
}

/// The same, steering back after the gap as `recovery` says.
fn verify_with(recovery: Recovery, mode: PlanMode, x_near: f64, width: f64) -> Verification {
    let table = load_table(concat!(env!("CARGO_MANIFEST_DIR"), "/tables/canid8.mesh").as_ref())
        .expect("committed table");
    let start = cycles::committed_u1().expect("committed limit cycle");
    let (_, _, far, terrain) = case_ground(&start, &[(x_near, width)]);
    let planner = SweepPlanner::new(false, recovery, PlannerCapacity::N16384);
    verify_logged(table, &start, &terrain, far, mode, &planner, false).0
}

#[test]
fn a_fall_past_the_far_edge_counts_as_after_the_gap_and_one_short_of_it_does_not() {
    // Replanning that runs u1 once its plan has run out (`--recovery
    // open-loop`, the default's rule before it steered back in both modes)
    // crosses 1.1 m / 0.45 m and falls eleven steps later; open loop's
    // 0.65 m / 0.50 m puts the front toe in the gap, the hip short of the
    // far edge; 1.2 m / 0.4 m crosses.
    let after = verify_with(Recovery::OpenLoop, PlanMode::Replan, 1.1, 0.45);
    assert_eq!(after.fell_after_gap, Some(true), "{after:?}");
    let at = verify(PlanMode::OpenLoop, 0.65, 0.5);
    assert_eq!(at.fell_after_gap, Some(false), "{at:?}");
    let crossed = verify(PlanMode::Replan, 1.2, 0.4);
    assert!(crossed.success, "{crossed:?}");
    assert_eq!(crossed.fell_after_gap, None);
}

#[test]
fn a_verification_lists_its_steps_controllers_with_the_failing_one_last() {
    // 1.1 m / 0.45 m replanning, u1 once the plan has run out: rl+5,
    // fl+5, fl+10, fl+10, rl-5, then u1 until the rear body pitches past
    // 60 deg.
    let count = |listed: &str| -> usize {
        listed
            .split(' ')
            .map(|c| {
                c.split_once('*')
                    .map_or(1, |(_, n)| n.parse().expect("a count"))
            })
            .sum()
    };
    let fell = verify_with(Recovery::OpenLoop, PlanMode::Replan, 1.1, 0.45);
    let listed = fell.controllers.as_deref().expect("8-DOF runs list them");
    // One entry per completed step and one for the step that fell.
    assert_eq!(count(listed), fell.steps + 1, "{listed}");
    assert!(listed.starts_with("rl+5 fl+5 fl+10*2 rl-5 u1*"), "{listed}");
    // A crossing: its plan, then u1 for the 20 steps past the far edge.
    let crossed = verify(PlanMode::Replan, 1.2, 0.4);
    let listed = crossed.controllers.as_deref().expect("listed");
    assert_eq!(count(listed), crossed.steps, "{listed}");
    let (plan, tail) = listed.rsplit_once(' ').expect("more than one entry");
    assert!(!plan.is_empty() && tail.starts_with("u1*"), "{listed}");
    let tail: usize = tail["u1*".len()..].parse().expect("a count");
    assert!(tail >= 19, "{listed}");
}
