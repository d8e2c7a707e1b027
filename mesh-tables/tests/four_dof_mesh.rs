//! The 4-DOF mesh (paper Sec. III-C): the same Alg. 1 as the 8-DOF one,
//! deterministic, and the committed summary regenerates byte for byte; the
//! sweep over it plans with the firmware's A* and is deterministic too.

#![allow(clippy::expect_used)]

use canid_firmware::PlannerConfig;
use canid_mesh_tables::four_dof::mesh::{mesh_four_dof, FourDofMap, DISTANCE_THRESHOLD};
use canid_mesh_tables::four_dof::sweep::{run_sweep, FourDofGraph};
use canid_shared::mesh_table::Successor;
use std::path::Path;

fn map() -> FourDofMap {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/4dof/controllers.json");
    FourDofMap::from_file(&path).expect("committed controllers")
}

#[test]
fn two_coarse_meshes_are_identical_and_start_on_the_fixed_points() {
    let map = map();
    let a = mesh_four_dof(&map, 0.5, 30_000, &()).expect("meshes");
    let b = mesh_four_dof(&map, 0.5, 30_000, &()).expect("meshes");
    assert_eq!(a.0, b.0);
    assert_eq!(
        serde_json::to_string(&a.1).expect("json"),
        serde_json::to_string(&b.1).expect("json")
    );
    let (mesh, summary) = a;
    // The six converged fixed points seed nodes 0..6, the nominal first,
    // and the nominal's fixed point maps to itself.
    assert_eq!(
        summary.seeded_by,
        ["L+0", "L-5", "L+5", "L+10", "L+15", "L+20"]
    );
    assert_eq!(summary.no_fixed_point, ["L-20", "L-15", "L-10"]);
    let nominal = map.nominal_index().expect("nominal");
    assert_eq!(
        mesh.transitions[nominal].successor,
        Successor::Node(0),
        "L+0 from its fixed point"
    );
}

#[test]
fn the_committed_mesh_summary_regenerates() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/4dof/mesh.json");
    let committed = std::fs::read_to_string(path).expect("committed summary");
    let (_, summary) = mesh_four_dof(&map(), DISTANCE_THRESHOLD, 30_000, &()).expect("meshes");
    let json = serde_json::to_string_pretty(&summary).expect("json") + "\n";
    assert_eq!(json, committed);
}

#[test]
fn a_small_sweep_is_deterministic_and_every_plan_is_simulated() {
    let map = map();
    let (mesh, _) = mesh_four_dof(&map, 0.5, 30_000, &()).expect("meshes");
    let graph = FourDofGraph::new(mesh, map.nominal_index().expect("nominal"));
    let cases = [(0.5, 0.06), (1.0, 0.1), (1.5, 0.2), (0.0, 0.4)];
    let config = PlannerConfig::four_dof();
    let strip = |mut v: Vec<canid_mesh_tables::sweep::SweepCase>| {
        for c in &mut v {
            c.astar_s = 0.0;
        }
        v
    };
    let a = strip(run_sweep(&map, &graph, &config, &cases).expect("sweeps"));
    let b = strip(run_sweep(&map, &graph, &config, &cases).expect("sweeps"));
    assert_eq!(a, b);
    for c in &a {
        assert_eq!(c.planned, c.open_loop.is_some(), "{c:?}");
        if let (Some(v), Some(predicted)) = (&c.open_loop, c.predicted_min_clearance_m) {
            assert!(predicted > 0.0 && v.steps <= c.plan_length + 5, "{c:?}");
        }
    }
    assert!(a.iter().any(|c| c.planned), "{a:?}");
}
