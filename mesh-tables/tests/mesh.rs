//! Meshing is deterministic, and the committed table is sound.

use canid_firmware::FirmwareConfig;
use canid_host_sim::{cycles, Model, SimConfig};
use canid_mesh_tables::mesh::{generate, reachable_scaling, StepContext, MAX_NODES};
use canid_shared::mesh_table::{encode, MeshTable, Successor};
use canid_shared::ModelParams;

fn ctx() -> StepContext {
    StepContext {
        model: Model::new(ModelParams::CANID),
        config: SimConfig::default(),
        firmware: FirmwareConfig::default(),
    }
}

#[test]
fn two_mesh_runs_give_identical_bytes() {
    let seed = cycles::committed_u1().expect("committed limit cycle");
    let c = ctx();
    let (mean, sigma) = reachable_scaling(&c, &seed);
    let run = || {
        encode(
            &generate(&c, &seed, 2.0, mean, sigma, MAX_NODES, &())
                .expect("meshes")
                .table_contents(),
        )
        .expect("encodes")
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    let t = MeshTable::parse(&a).expect("parses");
    assert!(t.node_count() > 3, "{} nodes", t.node_count());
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
