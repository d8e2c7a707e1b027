//! The controller search of Sec. III-B on the real step map: it reaches the
//! desired step length, reports failures as reasons, and is deterministic.

// A helper finds the nominal fixed point: a failure there fails the test.
#![allow(clippy::expect_used)]

use canid_mesh_tables::four_dof::control::Controller;
use canid_mesh_tables::four_dof::fixed_point::{find_fixed_point, FixedPointSettings};
use canid_mesh_tables::four_dof::nominal::{NOMINAL, NOMINAL_GUESS};
use canid_mesh_tables::four_dof::search::{
    evaluate, find_controller, newton_armijo, InnerStop, SearchSettings,
};
use canid_mesh_tables::four_dof::section::{Section, StepMap};

fn nominal_fixed_point() -> Section {
    let map = StepMap::paper();
    let settled = map
        .settle(&NOMINAL_GUESS, &NOMINAL, 30)
        .expect("the nominal bounds");
    let fp = find_fixed_point(
        &|s: &Section| map.map(s, &NOMINAL),
        &settled,
        &FixedPointSettings::default(),
    );
    assert!(fp.converged && fp.stable, "{fp:?}");
    fp.point
}

#[test]
fn the_search_reaches_a_step_length_3_cm_longer_and_is_deterministic() {
    let map = StepMap::paper();
    let start = nominal_fixed_point();
    let nominal_length = map
        .step(&start, &NOMINAL)
        .and_then(|r| r.step_length())
        .expect("nominal step");
    let target = nominal_length + 0.03;
    let settings = SearchSettings {
        max_iterations: 12,
        ..SearchSettings::default()
    };
    let found = find_controller(&map, &start, &NOMINAL.to_vector(), target, &settings);
    assert!(found.converged, "{:?}", found.failure);
    let last = found.rounds.last().expect("a round");
    assert!(last.cost < settings.outer_tolerance);
    // The cost is below 1e-2 only if |e| < (1e-2 / 5)^(1/3) cm = 0.13 cm.
    let u = Controller::from_vector(&found.u);
    let length = map
        .step(&found.state, &u)
        .and_then(|r| r.step_length())
        .expect("the found controller steps");
    assert!((length - target).abs() < 1.3e-3, "L {length} vs {target}");
    // Same inputs, same bits.
    let again = find_controller(&map, &start, &NOMINAL.to_vector(), target, &settings);
    assert_eq!(again.u.map(f64::to_bits), found.u.map(f64::to_bits));
    assert_eq!(again.state.map(f64::to_bits), found.state.map(f64::to_bits));
}

#[test]
fn alg_3_lowers_the_cost_from_the_nominal() {
    let map = StepMap::paper();
    let start = nominal_fixed_point();
    let settings = SearchSettings {
        max_iterations: 4,
        ..SearchSettings::default()
    };
    let length = map
        .step(&start, &NOMINAL)
        .and_then(|r| r.step_length())
        .expect("step");
    let target = length - 0.02;
    let before = evaluate(
        &map,
        &start,
        &NOMINAL.to_vector(),
        target,
        &settings.weights,
    );
    // 2 cm short: C = w_p |e|^3 = 40 at the fixed point.
    assert!((before.cost - 40.0).abs() < 1e-3, "{}", before.cost);
    let inner = newton_armijo(&map, &start, &NOMINAL.to_vector(), target, &settings);
    assert_eq!(inner.iterations, 4, "{:?}", inner.stop);
    assert!(
        inner.evaluation.cost < 0.05 * before.cost,
        "{}",
        inner.evaluation.cost
    );
}

#[test]
fn a_failing_start_is_a_reason_not_a_panic() {
    let map = StepMap::paper();
    // Far too low and slow to bound: the step fails, C = C2.
    let start: Section = [0.05, -0.6, -0.6, 0.0, -1.0, 0.0, 0.0];
    let settings = SearchSettings::default();
    let e = evaluate(&map, &start, &NOMINAL.to_vector(), -0.4, &settings.weights);
    assert_eq!(e.cost, settings.weights.failure_cost);
    assert!(e.failure.is_some());
    let inner = newton_armijo(&map, &start, &NOMINAL.to_vector(), -0.4, &settings);
    assert_eq!(inner.stop, InnerStop::StartFails);
    let outer = find_controller(&map, &start, &NOMINAL.to_vector(), -0.4, &settings);
    assert!(!outer.converged && outer.failure.is_some());
    // An inadmissible controller (t_switch < 0) is a failed step too.
    let mut u = NOMINAL;
    u.t_switch = -0.01;
    let e = evaluate(
        &map,
        &nominal_fixed_point(),
        &u.to_vector(),
        -0.4,
        &settings.weights,
    );
    assert_eq!(e.cost, settings.weights.failure_cost);
}
