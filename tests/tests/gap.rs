//! The firmware crosses a gap with the committed mesh table, planning on
//! board from its own sensors, open loop and replanning.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used, clippy::panic)]

use canid_firmware::{Navigator, PlanMode, PlannerConfig, HOST_PLANNER_NODES};
use canid_host_sim::files::load_table;
use canid_host_sim::model::split;
use canid_host_sim::{Gap, Leg, Terrain};
use canid_shared::Coordinate;
use canid_tests::u1_closed_loop;

fn cross(mode: PlanMode, x_near: f64, width: f64) -> (Vec<f64>, f64) {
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
        start: front_toe + x_near,
        width,
    };
    cl.sim.terrain = Terrain::with_gaps(vec![gap]);
    let mut cl = cl.with_navigator(Box::new(Navigator::<HOST_PLANNER_NODES>::new(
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
    let stats = cl
        .firmware()
        .expect("in-process")
        .planner()
        .0
        .as_ref()
        .expect("navigator")
        .stats();
    assert!(stats.plans >= 1, "{stats:?}");
    (feet, end[8 + Coordinate::X1.index()])
}

#[test]
fn crosses_a_0_4_m_gap_and_returns_to_bounding() {
    // Replanning crosses the README's example, 1.2 m ahead; open loop, on
    // the quantized loop, falls after that one (as the sweep shows, its plans
    // come true less often) and is tested 1.4 m ahead, which the sweep
    // reports crossed in both modes.
    for (mode, x_near) in [(PlanMode::Replan, 1.2), (PlanMode::OpenLoop, 1.4)] {
        let (_, vx) = cross(mode, x_near, 0.4);
        // Back near the limit cycle's 2.08 m/s hip speed at the apex.
        assert!((vx - 2.08).abs() < 0.1, "{mode:?}: hip speed {vx}");
    }
}
