//! What the controller sets can cross at all, in exact simulation: the
//! evidence behind `fl+10` (`canid_shared::controller`).

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_host_sim::cycles;
use canid_mesh_tables::reach::{case, Reach};
use canid_shared::ControllerSet;

fn reach(set: ControllerSet, x_near: f64, width: f64, depth: usize) -> Reach {
    let start = cycles::committed_u1().expect("the committed limit cycle");
    case(set, &start, &[(x_near, width)], depth).1
}

#[test]
fn no_sequence_of_the_papers_controllers_crosses_0_35_m_seen_0_5_m_ahead() {
    // Every sequence of up to three maneuvers, then u1: each puts a toe in
    // the gap within two steps. The guaranteed width from 0.5 m is 0.30 m
    // with these controllers, whatever the mesh and the planner.
    let found = reach(ControllerSet::Paper, 0.5, 0.35, 3);
    assert!(found.crossings.is_empty(), "{:?}", found.crossings[0]);
    // It did search: the first step's seven, and their successors, and
    // no branch ran out of steps before the gap.
    assert!(found.simulated_steps > 7, "{}", found.simulated_steps);
    assert_eq!(found.ran_out, 0);
    // Narrower, it finds the crossings the sweep plans.
    assert!(!reach(ControllerSet::Paper, 0.5, 0.30, 2)
        .crossings
        .is_empty());
}

#[test]
fn a_gap_beyond_the_search_is_reported_as_such() {
    let found = reach(ControllerSet::Paper, 30.0, 0.4, 1);
    assert!(found.crossings.is_empty());
    assert!(found.ran_out > 0, "{found:?}");
}

#[test]
fn fl_plus_10_crosses_0_4_m_seen_0_5_m_ahead_with_room_to_spare() {
    let found = reach(ControllerSet::Extended, 0.5, 0.40, 2);
    let best = found.crossings.first().expect("a crossing");
    assert!(best.clearance > 0.05, "{best:?}");
    assert_eq!(best.controllers[0].name(), "fl+10", "{best:?}");
    // The search is exhaustive: the best of depth 2 is among depth 3's.
    let deeper = reach(ControllerSet::Extended, 0.5, 0.40, 3);
    assert!(deeper.crossings[0].clearance >= best.clearance);
}
