//! One A* query on the committed mesh, and generating a coarse mesh.

use canid_firmware::planner::GapTask;
use canid_firmware::{Planner, PlannerConfig};
use canid_host_sim::cycles;
use canid_mesh_tables::mesh::canid8::{reachable_scaling, StepContext};
use canid_mesh_tables::mesh::{generate, MAX_NODES};
use canid_plant::{Model, SimConfig};
use canid_shared::mesh_table::MeshTable;
use canid_shared::ModelParams;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn planning(c: &mut Criterion) {
    let Ok(bytes) = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tables/canid8.mesh"))
    else {
        eprintln!("mesh-tables/tables/canid8.mesh missing: run the mesh command first");
        return;
    };
    let Ok(table) = MeshTable::parse(&bytes) else {
        eprintln!("the committed table does not parse");
        return;
    };
    let mut planner: Box<Planner<16384>> = Box::new(Planner::new());
    // A 0.4 m gap 1.2 m ahead of the front toe (the example of README.md
    // and docs/running.md): the front toe is about 0.6 m ahead of the rear
    // hip at the apex.
    let gap = GapTask::new(1.8, 2.2);
    let config = PlannerConfig::default();
    c.bench_function("astar_gap_1.2m_0.4m", |b| {
        b.iter(|| black_box(planner.plan(&table, 0, black_box(&gap), &config)))
    });
    let state = table.state(17);
    c.bench_function("nearest_node_linear_scan", |b| {
        b.iter(|| black_box(table.nearest(black_box(&state))))
    });

    let Ok(seed) = cycles::committed_u1() else {
        return;
    };
    let ctx = StepContext::new(
        Model::new(ModelParams::CANID),
        SimConfig::default(),
        canid_firmware::FirmwareConfig::default(),
        canid_shared::ControllerSet::Paper,
    );
    let (mean, sigma) = reachable_scaling(&ctx, &seed);
    let seed = seed.to_vector();
    let mut group = c.benchmark_group("mesh");
    group.sample_size(10);
    group.bench_function("generate_dthr_3.0", |b| {
        b.iter(|| black_box(generate(&ctx, &seed, 3.0, mean, sigma, MAX_NODES, 0, &())))
    });
    group.finish();
}

criterion_group!(benches, planning);
criterion_main!(benches);
