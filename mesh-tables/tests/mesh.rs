//! Meshing is deterministic, and the committed table is sound.

use canid_firmware::FirmwareConfig;
use canid_host_sim::{cycles, Model, SimConfig};
use canid_mesh_tables::mesh::canid8::{reachable_scaling, table_contents, StepContext};
use canid_mesh_tables::mesh::samples::{sample_transitions, verify_goals};
use canid_mesh_tables::mesh::{generate, MAX_NODES};
use canid_shared::mesh_table::{encode, MeshTable, Successor};
use canid_shared::ModelParams;

fn ctx() -> StepContext {
    StepContext {
        model: Model::new(ModelParams::CANID),
        config: SimConfig::default(),
        firmware: FirmwareConfig::default(),
        controllers: canid_shared::ControllerSet::Paper,
    }
}

#[test]
fn two_mesh_runs_give_identical_bytes_and_know_their_error() {
    let seed = cycles::committed_u1().expect("committed limit cycle");
    let c = ctx();
    let (mean, sigma) = reachable_scaling(&c, &seed);
    let seed = seed.to_vector();
    let run = || {
        let mut mesh = generate(&c, &seed, 3.0, mean, sigma, MAX_NODES, 3, &()).expect("meshes");
        sample_transitions(&c, &mut mesh, 4).expect("samples");
        let (candidates, goals) = verify_goals(&c, &mut mesh, 4, 1.0, 3).expect("goals");
        assert!(candidates >= 1 && goals <= candidates);
        assert!(mesh.goal[0], "the limit-cycle node is a goal");
        (encode(&table_contents(&mesh, 3)).expect("encodes"), mesh)
    };
    let ((a, mesh), (b, _)) = (run(), run());
    assert_eq!(a, b);
    let t = MeshTable::parse(&a).expect("parses");
    assert!(t.node_count() > 3, "{} nodes", t.node_count());
    assert_eq!(t.header().samples, 4);
    // Sampling measured something: some transition's footholds spread.
    assert!(
        mesh.transitions
            .iter()
            .any(|t| t.rear_spread > 0.0 || t.front_spread > 0.0),
        "no spread anywhere"
    );
}

#[test]
fn the_committed_table_parses_and_starts_on_the_limit_cycle() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tables/canid8.mesh");
    let bytes = std::fs::read(path).expect("committed table");
    assert!(
        bytes.len() <= 512 * 1024,
        "{} bytes over the 512 KiB budget",
        bytes.len()
    );
    let t = MeshTable::parse(&bytes).expect("parses");
    let u1 = cycles::committed_u1()
        .expect("limit cycle")
        .to_vector()
        .map(|v| v as f32);
    let (node, distance) = t.nearest(&u1);
    assert_eq!(node, t.header().limit_cycle_node as usize);
    assert!(distance < 0.01, "{distance}");
    // u1 from the limit-cycle node stays there.
    assert_eq!(
        t.transition(node, 0).successor,
        Successor::Node(node as u16)
    );
}
