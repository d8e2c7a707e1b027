use canid_firmware::FirmwareConfig;
use canid_host_sim::closed_loop::{apex_map, com_position, com_velocity};
use canid_host_sim::*;
use canid_shared::{ControllerId, ModelParams};

fn main() {
    let model = Model::new(ModelParams::CANID);
    let cfg = SimConfig::default();
    let fw = FirmwareConfig::default();
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let y1 = args.first().copied().unwrap_or(0.40);
    let vx = args.get(1).copied().unwrap_or(2.1);
    let mut a = ApexState::from_vector(&[
        (-59.5f64).to_radians(), 0.0, 0.0, (-66.5f64).to_radians(), 0.3, 0.3, y1,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, vx, 0.0,
    ]);
    for k in 0..40 {
        match apex_map(&model, &cfg, &fw, ControllerId::PRIMARY, &a, 1000.0) {
            Ok(r) => {
                let v = com_velocity(&model, &r.end);
                let c = com_position(&model, &r.end);
                println!("{k:2} T={:.4} adv={:.4} comy={:.4} vx={:.4} th2={:.2} th3={:.2} y1={:.4} th2d={:.3} fr={:.2} feet={:?}",
                    r.period(), r.hip_advance(), c[1], v[0], r.end[1].to_degrees(), r.end[2].to_degrees(), r.end[7], r.end[9],
                    r.max_friction_ratio, r.footholds.iter().map(|f| (f.leg.name(), (f.time*1000.0).round()/1000.0)).collect::<Vec<_>>());
                a = r.end_apex();
            }
            Err(e) => { println!("{k}: fail {e}"); break; }
        }
    }
}
