//! The Monte Carlo's draws reach the closed loop: the plant a draw names is
//! the robot the firmware meets.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::capacity::PlannerCapacity;
use canid_host_sim::{cycles, files::load_table};
use canid_mesh_tables::robustness::{draws, run_draw, Distribution, Draw};
use canid_mesh_tables::sweep::{Recovery, SweepPlanner};

/// A draw of the nominal robot (no latency, every factor 1, no friction
/// limit, no noise) at a small gap, with `latency_ms` of sensor latency.
fn nominal_draw(latency_ms: f64) -> Draw {
    let mut d = draws(&Distribution::realistic(), 1, 1).remove(0);
    d.plant.latency_ms = latency_ms;
    d.plant.friction_mu = None;
    d.plant.noise_factor = 0.0;
    for (_, f) in &mut d.plant.scale {
        *f = 1.0;
    }
    d.x_near = 1.0;
    d.w_gap = 0.1;
    d
}

#[test]
fn a_draw_s_latency_is_the_robot_s() {
    let table = load_table(concat!(env!("CARGO_MANIFEST_DIR"), "/tables/canid8.mesh").as_ref())
        .expect("committed table");
    let start = cycles::committed_u1().expect("committed limit cycle");
    let planner = SweepPlanner::new(false, Recovery::Policy, PlannerCapacity::N16384);
    // The nominal robot crosses, as in the sweep.
    let nominal = run_draw(table, &start, &nominal_draw(0.0), &planner).expect("runs");
    assert!(nominal.replan.success, "{:?}", nominal.replan);
    assert!(nominal.open_loop.success, "{:?}", nominal.open_loop);
    // 10 ms of sensor latency: u1 falls within a few steps
    // (docs/robustness.md), before the gap.
    let late = run_draw(table, &start, &nominal_draw(10.0), &planner).expect("runs");
    for v in [&late.replan, &late.open_loop] {
        assert!(!v.success, "{v:?}");
        assert!(v.steps < 10, "{v:?}");
    }
}
