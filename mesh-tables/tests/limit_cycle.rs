//! u1 has a stable limit cycle, found again from the committed fixed point.
//! The loop runs through the CAN codec, so the apex map is piecewise
//! constant at the scale of the signal quanta: the eigenvalues depend on the
//! difference step (reported), and stability is also shown directly, by
//! iterating the map.

use canid_firmware::FirmwareConfig;
use canid_host_sim::cycles;
use canid_mesh_tables::{find_limit_cycle, NewtonSettings};
use canid_plant::{Model, SimConfig};
use canid_shared::{ControllerId, ModelParams};

fn tight() -> SimConfig {
    SimConfig::reference()
}

#[test]
fn u1_is_stable_and_its_eigenvalues_are_robust_to_the_difference_step() {
    let model = Model::new(ModelParams::CANID);
    let start = cycles::committed_u1().expect("committed limit cycle");
    let run = |fd_step: f64| {
        find_limit_cycle(
            &model,
            &tight(),
            &FirmwareConfig::default(),
            ControllerId::PRIMARY,
            &start,
            &NewtonSettings {
                fd_step,
                ..NewtonSettings::default()
            },
        )
    };
    let a = run(NewtonSettings::default().fd_step);
    assert!(a.converged, "residual {}", a.residual);
    assert!(a.stable, "{:?}", a.eigenvalue_abs);
    assert_eq!(a.eigenvalue_abs.len(), 15);
    assert!(
        a.eigenvalue_abs.windows(2).all(|w| w[0] >= w[1]),
        "sorted descending"
    );
    assert!(
        (1.5..3.0).contains(&a.flight_velocity_mps),
        "{}",
        a.flight_velocity_mps
    );
    assert!((0.3..0.8).contains(&a.step_length_m), "{}", a.step_length_m);
    // A larger step sees the same side of 1.
    let b = run(2e-2);
    let (la, lb) = (a.eigenvalue_abs[0], b.eigenvalue_abs[0]);
    eprintln!("u1 |lambda|max: {la:.4} (fd 1e-2), {lb:.4} (fd 2e-2)");
    assert!(b.converged && lb < 1.0, "|lambda|max {lb} at fd 2e-2");
}

#[test]
fn a_perturbed_u1_bound_returns_to_its_fixed_point() {
    // Stability without finite differences: iterate the map itself. The
    // quantized loop wanders about its fixed point (distance ~0.003-0.017
    // in these unscaled apex coordinates, measured), so the test asks that
    // a perturbation well above that floor dies down to it and stays there.
    let model = Model::new(ModelParams::CANID);
    let fixed = cycles::committed_u1().expect("committed limit cycle");
    let mut x = fixed;
    x.x1_dot += 0.08;
    x.th2_dot += 0.2;
    let distance = |a: &canid_plant::ApexState| {
        let (u, v) = (a.to_vector(), fixed.to_vector());
        u.iter()
            .zip(v)
            .map(|(p, q)| (p - q) * (p - q))
            .sum::<f64>()
            .sqrt()
    };
    let d0 = distance(&x);
    let steps = 24;
    let mut distances = Vec::new();
    for _ in 0..steps {
        x = canid_host_sim::apex_map(
            &model,
            &tight(),
            &FirmwareConfig::default(),
            ControllerId::PRIMARY,
            &x,
        )
        .expect("u1 recovers")
        .end_apex();
        distances.push(distance(&x));
    }
    eprintln!("perturbation {d0:.4}, then {distances:.4?}");
    // The first steps move mostly the fast leg rates (the distance is not
    // scaled); the last third must be down at the floor.
    let late = distances[16..].iter().fold(0.0f64, |m, d| m.max(*d));
    assert!(late < 0.2 * d0, "still {late} away after 16 steps");
}
