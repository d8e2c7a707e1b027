use canid_firmware::FirmwareConfig;
use canid_host_sim::*;
use canid_host_sim::integrator::Tolerances;
use canid_shared::{ControllerId, ModelParams};

fn main() {
    let model = Model::new(ModelParams::CANID);
    let fw = FirmwareConfig::default();
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let rtol = args.first().copied().unwrap_or(1e-7);
    let mut cfg = SimConfig::default();
    cfg.tolerances = Tolerances { relative: rtol, absolute: rtol * 1e-2, ..Tolerances::default() };
    let a = ApexState::from_vector(&[-1.0384,0.0398,0.0150,-1.1606,0.3,0.3,0.2899,0.0,-0.6,0.0,0.0,0.0,0.0,2.1,0.0]);
    let mut cl = ClosedLoop::new(model, Terrain::flat(), cfg, &fw, &a, ControllerId::PRIMARY, 1000.0);
    let t0 = std::time::Instant::now();
    let mut n = 0;
    for _ in 0..200 { if cl.run_step().is_err() { println!("fail"); break; } n += 1; }
    let wall = t0.elapsed().as_secs_f64();
    let st = cl.sim.integrator_stats();
    let sim_t = cl.sim.state.time;
    println!("rtol {rtol}: {n} steps, sim {sim_t:.2}s wall {wall:.3}s  rtf {:.0}x  accepted {} rejected {} evals {} per-ms {:.2}, vx {:.4}",
        sim_t / wall, st.0, st.1, st.2, st.2 as f64 / (sim_t * 1000.0), cl.sim.state.x[14]);
}
