//! u1 has a stable limit cycle, found again from the committed fixed point.
//! The loop runs through the CAN codec, so the apex map is piecewise
//! constant at the scale of the signal quanta: its stability is estimated
//! by least squares over clouds of perturbations (mesh_tables::stability),
//! and also shown directly, by iterating the map.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::FirmwareConfig;
use canid_host_sim::cycles;
use canid_mesh_tables::{find_limit_cycle, NewtonSettings, StabilitySettings};
use canid_plant::{Model, SimConfig};
use canid_shared::{ControllerId, ModelParams};

fn tight() -> SimConfig {
    SimConfig::reference()
}

/// The committed limit-cycle file, as JSON.
fn committed() -> serde_json::Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/limit-cycles.json");
    let text = std::fs::read_to_string(path).expect("committed limit cycles");
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn the_committed_stability_figures_are_estimates_with_a_narrow_interval() {
    let cycles = committed();
    let cycles = cycles.as_array().expect("a list");
    let u1 = cycles
        .iter()
        .find(|c| c["name"] == "u1")
        .expect("u1 is there");
    assert_eq!(u1["stable"], true);
    let leading = u1["eigenvalue_abs"][0].as_f64().expect("a number");
    let low = u1["eigenvalue_abs_interval"][0].as_f64().expect("low");
    let high = u1["eigenvalue_abs_interval"][1].as_f64().expect("high");
    assert!(low <= high && high < 1.0, "[{low}, {high}]");
    assert!(
        high - low < 0.1,
        "u1's interval [{low}, {high}] is 0.1 or wider"
    );
    // The codec-free map tells the same within the spread of the radii.
    let free = u1["without_codec"]["leading_eigenvalue_abs"]
        .as_f64()
        .expect("the cross-check");
    assert!(
        (free - leading).abs() < high - low + 0.05,
        "{free} against {leading}"
    );
    // Every converged cycle has its estimate, every other none.
    for c in cycles {
        let converged = c["converged"] == true;
        let fits = c["stability_fits"].as_array().map_or(0, Vec::len);
        assert_eq!(fits, if converged { 3 } else { 0 }, "{}", c["name"]);
        assert_eq!(c["eigenvalue_abs_interval"].is_null(), !converged);
    }
}

#[test]
fn u1_is_found_again_stable_and_its_estimate_agrees_with_the_committed_one() {
    let model = Model::new(ModelParams::CANID);
    let start = cycles::committed_u1().expect("committed limit cycle");
    // Fewer pairs than the committed run (240 against 480 per radius) and
    // no cross-check: a quicker estimate with a wider spread.
    let settings = NewtonSettings {
        stability: StabilitySettings {
            pairs: 240,
            without_codec: false,
        },
        ..NewtonSettings::default()
    };
    let a = find_limit_cycle(
        &model,
        &tight(),
        &FirmwareConfig::default(),
        ControllerId::PRIMARY,
        &start,
        &settings,
    );
    assert!(a.converged, "residual {}", a.residual);
    assert!(a.stable, "{:?}", a.eigenvalue_abs);
    assert_eq!(a.eigenvalue_abs.len(), 15);
    assert!(
        a.eigenvalue_abs.windows(2).all(|w| w[0] >= w[1]),
        "sorted descending"
    );
    assert!(a.without_codec.is_none());
    assert!(
        (1.5..3.0).contains(&a.flight_velocity_mps),
        "{}",
        a.flight_velocity_mps
    );
    assert!((0.3..0.8).contains(&a.step_length_m), "{}", a.step_length_m);
    let committed = committed();
    let u1 = &committed[0];
    let leading = u1["eigenvalue_abs"][0].as_f64().expect("a number");
    let interval = a.eigenvalue_abs_interval.expect("an interval");
    eprintln!(
        "u1 |lambda|max {:.4}, radii {interval:.4?}; committed {leading:.4}",
        a.eigenvalue_abs[0]
    );
    assert!((a.eigenvalue_abs[0] - leading).abs() < 0.1);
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
