//! One closed-loop stride (apex to apex under u1, firmware at 1 kHz), the
//! unit of work of the limit-cycle search and the mesh. The real-time factor
//! is the stride's simulated period (printed) over the measured time.

use canid_firmware::FirmwareConfig;
use canid_host_sim::{apex_map, cycles};
use canid_plant::{Model, SimConfig};
use canid_shared::{ControllerId, ModelParams};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn stride(c: &mut Criterion) {
    let Ok(start) = cycles::committed_u1() else {
        eprintln!("results/limit-cycles.json missing: run the limit-cycle command first");
        return;
    };
    let model = Model::new(ModelParams::CANID);
    let config = SimConfig::default();
    let firmware = FirmwareConfig::default();
    let step = |m: &Model| apex_map(m, &config, &firmware, ControllerId::PRIMARY, &start);
    if let Ok(s) = step(&model) {
        eprintln!("one u1 stride simulates {:.4} s", s.period());
    }
    c.bench_function("closed_loop_stride_u1_1khz", |b| {
        b.iter(|| black_box(step(black_box(&model))))
    });
    let x = start.to_state(0.0);
    let flight = canid_plant::model::DiscreteState::flight(&model.params);
    let act = canid_plant::Actuation::default();
    c.bench_function("model_derivative", |b| {
        b.iter(|| black_box(model.derivative(black_box(&x), &act, &flight)))
    });
}

criterion_group!(benches, stride);
criterion_main!(benches);
