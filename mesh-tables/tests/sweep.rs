//! The sweep's verification tells a fall after the gap from one at it.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::capacity::PlannerCapacity;
use canid_firmware::PlanMode;
use canid_host_sim::{cycles, files::load_table};
use canid_mesh_tables::sweep::{case_ground, verify_logged, Recovery, SweepPlanner, Verification};
use canid_plant::ApexState;

fn verify(mode: PlanMode, x_near: f64, width: f64) -> Verification {
    verify_with(Recovery::Policy, mode, x_near, width)
}

/// The same, steering back after the gap as `recovery` says.
fn verify_with(recovery: Recovery, mode: PlanMode, x_near: f64, width: f64) -> Verification {
    let start = cycles::committed_u1().expect("committed limit cycle");
    verify_from(&start, recovery, mode, x_near, width)
}

/// The same, from the apex `start` instead of u1's fixed point.
fn verify_from(
    start: &ApexState,
    recovery: Recovery,
    mode: PlanMode,
    x_near: f64,
    width: f64,
) -> Verification {
    let table = load_table(concat!(env!("CARGO_MANIFEST_DIR"), "/tables/canid8.mesh").as_ref())
        .expect("committed table");
    let (_, _, far, terrain) = case_ground(start, &[(x_near, width)]);
    let planner = SweepPlanner::new(false, recovery, PlannerCapacity::N16384);
    verify_logged(table, start, &terrain, far, mode, &planner, false).0
}

#[test]
fn a_fall_past_the_far_edge_counts_as_after_the_gap_and_one_short_of_it_does_not() {
    // From u1's fixed point no run falls after the gap on the committed
    // tables: the committed sweeps count none, and neither did the grid
    // and off-grid cases with the other recoveries and the paper's
    // planner when the tables were regenerated for the linkage ramps. So
    // the fall after the gap starts slow: u1's fixed point with the hip
    // 1.2 m/s slower, a 0.05 m gap 0.5 m ahead (found again when the
    // tables were meshed with the linkages carried). Replanning that runs
    // u1 once its plan has run out (`--recovery open-loop`) runs rl+5,
    // f+2, rl+5, f-2, rl-5*2, u1*17, the rear hip past the far edge, and
    // falls; steering back (the default) crosses. Open loop's 1.9 m /
    // 0.65 m puts the front toe in the gap in its fifth step, the hip
    // short of the far edge; replanning crosses it.
    let mut slow = cycles::committed_u1().expect("committed limit cycle");
    slow.x1_dot -= 1.2;
    let after = verify_from(&slow, Recovery::OpenLoop, PlanMode::Replan, 0.5, 0.05);
    assert_eq!(after.fell_after_gap, Some(true), "{after:?}");
    assert!(after.steps >= 20, "{after:?}");
    let steered = verify_from(&slow, Recovery::Policy, PlanMode::Replan, 0.5, 0.05);
    assert!(steered.success, "{steered:?}");
    let at = verify(PlanMode::OpenLoop, 1.9, 0.65);
    assert_eq!(at.fell_after_gap, Some(false), "{at:?}");
    let in_gap = at.failure.as_deref().expect("a failure");
    assert!(in_gap.contains("front toe touched down in a gap"), "{at:?}");
    let crossed = verify(PlanMode::Replan, 1.9, 0.65);
    assert!(crossed.success, "{crossed:?}");
    assert_eq!(crossed.fell_after_gap, None);
}

#[test]
fn a_verification_lists_its_steps_controllers_with_the_failing_one_last() {
    // Open loop at 1.9 m / 0.65 m: u1, u1, f-2, fl+10, then the front
    // toe touches down in the gap in f-2's step.
    let count = |listed: &str| -> usize {
        listed
            .split(' ')
            .map(|c| {
                c.split_once('*')
                    .map_or(1, |(_, n)| n.parse().expect("a count"))
            })
            .sum()
    };
    let fell = verify(PlanMode::OpenLoop, 1.9, 0.65);
    assert!(!fell.success, "{fell:?}");
    let listed = fell.controllers.as_deref().expect("8-DOF runs list them");
    // One entry per completed step and one for the step that fell.
    assert_eq!(count(listed), fell.steps + 1, "{listed}");
    assert_eq!(listed, "u1*2 f-2 fl+10 f-2");
    // A crossing: its plan, then u1 for the 20 steps past the far edge
    // (1.9 m / 0.65 m replanning: u1*3, fl+10, fl+5, fl+10, u1*19).
    let crossed = verify(PlanMode::Replan, 1.9, 0.65);
    let listed = crossed.controllers.as_deref().expect("listed");
    assert_eq!(count(listed), crossed.steps, "{listed}");
    let (plan, tail) = listed.rsplit_once(' ').expect("more than one entry");
    assert!(!plan.is_empty() && tail.starts_with("u1*"), "{listed}");
    let tail: usize = tail["u1*".len()..].parse().expect("a count");
    assert!(tail >= 19, "{listed}");
}
