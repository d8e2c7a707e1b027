//! The firmware crosses a gap with the committed mesh table, planning on
//! board from its own sensors, open loop and replanning.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used, clippy::panic)]

use canid_firmware::{Navigator, PlanMode, PlannerConfig};
use canid_host_sim::closed_loop::load_table;
use canid_host_sim::model::split;
use canid_host_sim::{Gap, Leg, Terrain};
use canid_shared::Coordinate;
use canid_tests::u1_closed_loop;

fn cross(mode: PlanMode) -> (Vec<f64>, f64) {
    let table = load_table(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../mesh-tables/tables/canid8.mesh"
        )
        .as_ref(),
    )
    .expect("committed table");
    let mut cl = u1_closed_loop().expect("limit cycle");
    let front_toe = cl
        .sim
        .model
        .toe_position(Leg::Front, &split(&cl.sim.state.x).0)[0];
    let gap = Gap {
        start: front_toe + 1.2,
        width: 0.4,
    };
    cl.sim.terrain = Terrain::with_gaps(vec![gap]);
    let mut cl = cl.with_navigator(Box::new(Navigator::new(
        table,
        PlannerConfig::default(),
        mode,
    )));
    let mut feet = Vec::new();
    let mut last = None;
    for k in 0..16 {
        let step = cl
            .run_step()
            .unwrap_or_else(|e| panic!("{mode:?}: fell in step {}: {e}", k + 1));
        feet.extend(step.footholds.iter().map(|f| f.position[0]));
        last = Some(step);
    }
    let end = last.expect("steps").end;
    assert!(
        end[Coordinate::X1.index()] > gap.end() + 2.0,
        "did not get past the gap"
    );
    for x in &feet {
        assert!(!gap.contains(*x), "{mode:?}: a foothold at {x} in the gap");
    }
    let stats = cl.firmware.planner().0.as_ref().expect("navigator").stats;
    assert!(stats.plans >= 1, "{stats:?}");
    (feet, end[8 + Coordinate::X1.index()])
}

#[test]
fn crosses_a_0_4_m_gap_seen_1_2_m_ahead_and_returns_to_bounding() {
    for mode in [PlanMode::OpenLoop, PlanMode::Replan] {
        let (_, vx) = cross(mode);
        // Back near the limit cycle's 2.08 m/s hip speed at the apex.
        assert!((vx - 2.08).abs() < 0.1, "{mode:?}: hip speed {vx}");
    }
}
