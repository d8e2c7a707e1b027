//! A restart from an apex continues the run that reached it when it takes
//! the run's linkages ([`StepRecord::end_linkages`]), and without them the
//! apex map is what it was.

use canid_firmware::FirmwareConfig;
use canid_host_sim::{apex_map, apex_map_with_linkages, cycles, ClosedLoop, StepRecord};
use canid_plant::{ApexState, Model, SimConfig, Terrain};
use canid_shared::random::Random;
use canid_shared::{ControllerId, ModelParams};

/// The first foothold relative to the rear hip at the step's start, m.
fn first_foothold(step: &StepRecord) -> Option<f64> {
    let x1 = canid_shared::Coordinate::X1.index();
    step.footholds
        .first()
        .map(|f| f.position[0] - step.start[x1])
}

/// How far `restart`'s first foothold is from `run`'s, m.
fn foothold_error(restart: &StepRecord, run: &StepRecord) -> f64 {
    match (first_foothold(restart), first_foothold(run)) {
        (Some(a), Some(b)) => (a - b).abs(),
        (None, None) => 0.0,
        _ => f64::INFINITY,
    }
}

#[test]
fn a_restart_with_a_steps_end_linkages_continues_the_run() {
    let start = cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let config = SimConfig::default();
    let firmware = FirmwareConfig::default();
    let controller = |draws: &mut Random| {
        ControllerId::new(draws.below(8) as u8).expect("one of the extended set")
    };
    let mut draws = Random::new(1);
    // (restored, settled) first-foothold errors at apexes with a ramp
    // under way.
    let mut errors = Vec::new();
    for _ in 0..12 {
        // A maneuver of four random controllers, then u1.
        let first = controller(&mut draws);
        let plan: Vec<ControllerId> = (0..3).map(|_| controller(&mut draws)).collect();
        let mut run = ClosedLoop::new(
            model.clone(),
            Terrain::flat(),
            config,
            &firmware,
            &start,
            first,
        );
        if let Some(f) = run.firmware() {
            assert!(f.schedule_mut().set(&plan).is_ok());
        }
        let controllers: Vec<ControllerId> = [first]
            .into_iter()
            .chain(plan)
            .chain([ControllerId::PRIMARY; 2])
            .collect();
        let mut previous: Option<StepRecord> = None;
        for &u in &controllers {
            let apex = ApexState::from_state(&run.sim.state.x);
            let Ok(step) = run.run_step() else { break };
            if let Some(previous) = previous.filter(|p| p.end_linkages.moving()) {
                // The record holds the linkages the run had at its end.
                let linkages = previous.end_linkages;
                let restored =
                    apex_map_with_linkages(&model, &config, &firmware, u, &apex, Some(&linkages));
                let settled = apex_map(&model, &config, &firmware, u, &apex);
                if let (Ok(r), Ok(s)) = (restored, settled) {
                    errors.push((foothold_error(&r, &step), foothold_error(&s, &step)));
                }
            }
            previous = Some(step);
        }
    }
    assert!(errors.len() >= 10, "{} apexes with a ramp", errors.len());
    let restored = errors.iter().map(|e| e.0).fold(0.0, f64::max);
    // A settled restart can miss a touchdown the run makes, or make one it
    // does not (an infinite error).
    let settled_off = errors.iter().filter(|e| e.1 > 5e-3).count();
    println!(
        "{} apexes with a ramp under way: largest first-foothold error restored {:.2} mm; settled, {settled_off} over 5 mm",
        errors.len(),
        restored * 1e3,
    );
    // Not to the last bit: the restart's firmware starts afresh with its
    // ticks on a grid from the apex, the run's on one from its start, so a
    // restart of a run from an apex no ramp reaches is as far off
    // (measured, 40 runs: p90 0.1 mm, largest 2 mm).
    assert!(restored < 2.5e-3, "restored: {restored}");
    assert!(settled_off >= 3, "settled: {settled_off} over 5 mm");
}

#[test]
fn without_linkages_the_apex_map_is_unchanged() {
    let start = cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let config = SimConfig::default();
    let firmware = FirmwareConfig::default();
    for u in [ControllerId::PRIMARY, ControllerId::new(3).expect("u4")] {
        let plain = apex_map(&model, &config, &firmware, u, &start);
        let none = apex_map_with_linkages(&model, &config, &firmware, u, &start, None);
        assert_eq!(plain, none);
    }
    // At u1's apex the linkages are at rest, the rear retracted and the
    // front extended: what settling them at the fixed point gives, so
    // that restoring them changes nothing, to the last bit.
    let step =
        apex_map(&model, &config, &firmware, ControllerId::PRIMARY, &start).expect("u1 bounds");
    assert!(!step.end_linkages.moving());
    assert_eq!(step.end_linkages.extended, [false, true]);
    let restored = apex_map_with_linkages(
        &model,
        &config,
        &firmware,
        ControllerId::PRIMARY,
        &start,
        Some(&step.end_linkages),
    );
    assert_eq!(restored, Ok(step));
}
