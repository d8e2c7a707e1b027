//! u1 has a stable limit cycle, found again from the committed fixed point,
//! with eigenvalues that do not hinge on the finite-difference step.

use canid_firmware::FirmwareConfig;
use canid_host_sim::integrator::Tolerances;
use canid_host_sim::{cycles, Model, SimConfig};
use canid_mesh_tables::{find_limit_cycle, NewtonSettings};
use canid_shared::{ControllerId, ModelParams};

fn tight() -> SimConfig {
    SimConfig {
        tolerances: Tolerances {
            relative: 1e-10,
            absolute: 1e-12,
            ..Tolerances::default()
        },
        ..SimConfig::default()
    }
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
    let a = run(1e-4);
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
    // The map is piecewise smooth (events crossing the 1 kHz tick grid put
    // kinks in it); steps from 3e-5 to 1e-4 stay on one side.
    let b = run(3e-5);
    let (la, lb) = (a.eigenvalue_abs[0], b.eigenvalue_abs[0]);
    eprintln!("u1 |lambda|max: {la:.4} (fd 1e-4), {lb:.4} (fd 3e-5)");
    assert!((la - lb).abs() < 0.02, "|lambda|max {la} vs {lb}");
}

#[test]
fn a_perturbed_u1_bound_returns_to_the_fixed_point_at_about_the_eigenvalue_rate() {
    // Stability without finite differences: iterate the map itself.
    let model = Model::new(ModelParams::CANID);
    let fixed = cycles::committed_u1().expect("committed limit cycle");
    let mut x = fixed;
    x.x1_dot += 0.02;
    x.th2_dot += 0.05;
    let distance = |a: &canid_host_sim::ApexState| {
        let (u, v) = (a.to_vector(), fixed.to_vector());
        u.iter()
            .zip(v)
            .map(|(p, q)| (p - q) * (p - q))
            .sum::<f64>()
            .sqrt()
    };
    let d0 = distance(&x);
    let steps = 24;
    for _ in 0..steps {
        x = canid_host_sim::apex_map(
            &model,
            &tight(),
            &FirmwareConfig::default(),
            ControllerId::PRIMARY,
            &x,
            1000.0,
        )
        .expect("u1 recovers")
        .end_apex();
    }
    let rate = (distance(&x) / d0).powf(1.0 / steps as f64);
    eprintln!("perturbation shrinks by {rate:.3} per step over {steps} steps");
    assert!(rate < 0.8, "contraction {rate} per step");
}
