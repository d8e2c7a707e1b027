//! The hybrid system's contact invariants, over many simulated steps of the
//! closed loop (random maneuver sequences from the u1 limit cycle, each
//! followed by u1):
//! * out of contact, a toe is never below the surface under it: the ground
//!   (y = 0), or, for a few ms after a liftoff, the dent it left, which
//!   relaxes back with `c_gnd / k_gnd`;
//! * no discrete transition (touchdown, liftoff, a 4-bar ramp's start,
//!   adhesion, a foot switch) changes the energy balance, with damping and
//!   actuation on;
//! * no run ends in an event storm;
//! * no liftoff is undone by rounding: a toe that touches down again within
//!   1 ms of its liftoff really came back down (the test says what that
//!   means);
//! * with Coulomb friction on, the ground force at every contact tick is
//!   within the friction cone, and the invariants above still hold.

mod scenarios;

use canid_firmware::FirmwareConfig;
use canid_host_sim::closed_loop::{ClosedLoop, TickSample};
use canid_host_sim::output::trajectory_csv;
use canid_plant::{Leg, Model, SimConfig, Terrain};
use canid_shared::{ControllerId, ModelParams, DOF};

/// How far below y = 0 the relaxing dent may hold a toe out of contact, m:
/// the ground's deflection at a liftoff (`tau * vy`, about a millimetre at
/// the speeds of a bound) with a wide margin.
const DENT_DEPTH_BOUND: f64 = 0.005;

/// How long after its liftoff a toe may still be below y = 0, s: ten of the
/// ground's time constants (1.47 ms each) shrink the dent to 5e-5 of its
/// depth.
const DENT_LIFETIME: f64 = 10.0 * 110.0 / 7.5e4;

/// A small deterministic generator (xorshift64), so the cases are fixed.
struct Cases(u64);

impl Cases {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn sequence(&mut self) -> Vec<ControllerId> {
        let len = 1 + (self.next() % 3) as usize;
        (0..len)
            .filter_map(|_| ControllerId::new((self.next() % 7) as u8).ok())
            .collect()
    }
}

struct Violation {
    time: f64,
    leg: Leg,
    height: f64,
    since_liftoff: f64,
}

/// Every tick at which a toe out of contact is deeper than the dent allows,
/// or below y = 0 longer after its liftoff than the dent lasts.
fn toe_violations(model: &Model, log: &[TickSample]) -> (Vec<Violation>, f64) {
    let mut last_liftoff = [f64::NEG_INFINITY; 2];
    let mut was_in_contact = [false; 2];
    let mut lowest: f64 = 0.0;
    let mut violations = Vec::new();
    for s in log {
        let q: [f64; DOF] = core::array::from_fn(|i| s.x[i]);
        for leg in Leg::BOTH {
            let i = leg.index();
            if was_in_contact[i] && !s.contact[i] {
                last_liftoff[i] = s.time;
            }
            was_in_contact[i] = s.contact[i];
            if s.contact[i] {
                continue;
            }
            let height = model.toe_position(leg, &q)[1];
            lowest = lowest.min(height);
            let since_liftoff = s.time - last_liftoff[i];
            if height < -DENT_DEPTH_BOUND || (height < 0.0 && since_liftoff > DENT_LIFETIME) {
                violations.push(Violation {
                    time: s.time,
                    leg,
                    height,
                    since_liftoff,
                });
            }
        }
    }
    (violations, lowest)
}

#[test]
fn toes_stay_above_the_surface_and_transitions_keep_the_energy_balance() {
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let mut cases = Cases(0x5EED_CA5E);
    let (mut lowest, mut largest_jump, mut steps, mut falls) = (0.0f64, 0.0f64, 0, 0);
    for case in 0..60 {
        let sequence = cases.sequence();
        let mut cl = ClosedLoop::new(
            model.clone(),
            Terrain::flat(),
            SimConfig::default(),
            &FirmwareConfig::default(),
            &start,
            sequence[0],
        )
        .with_trajectory();
        if let Some(fw) = cl.firmware() {
            for c in &sequence[1..] {
                fw.schedule_mut().push(*c).expect("short schedule");
            }
        }
        for _ in 0..sequence.len() + 12 {
            match cl.run_step() {
                Ok(_) => steps += 1,
                Err(e) => {
                    assert_ne!(e.code(), "event_storm", "case {case} {sequence:?}: {e}");
                    falls += 1;
                    break;
                }
            }
        }
        let log = cl.trajectory.take().expect("logged");
        let (violations, low) = toe_violations(&model, &log);
        lowest = lowest.min(low);
        if let Some(v) = violations.first() {
            panic!(
                "case {case} {sequence:?}: {} of {} ticks with a toe below the surface out of contact; first at t = {:.4} s, {} toe at y = {:.4} m, {:.4} s after its liftoff",
                violations.len(),
                log.len(),
                v.time,
                v.leg.name(),
                v.height,
                v.since_liftoff
            );
        }
        largest_jump = largest_jump.max(cl.sim.state.largest_transition_energy_jump);
    }
    eprintln!(
        "{steps} steps: lowest toe out of contact {lowest:.5} m, largest energy change at a transition {largest_jump:.2e} J, {falls} falls"
    );
    assert!(steps > 600, "only {steps} steps");
    // Measured 7.1e-15 J (docs/physics-tests.md); the bound about ten
    // times that.
    assert!(
        largest_jump < 1e-13,
        "a transition changed the energy balance by {largest_jump:e} J"
    );
}

#[test]
fn the_toe_invariant_check_sees_a_toe_through_the_floor() {
    // The check itself: a toe 0.02 m below ground out of contact is found.
    let model = Model::new(ModelParams::CANID);
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let mut x = start.to_state(0.0);
    // Rear leg straight down from a hip 0.28 m up: the toe at y = -0.02 m.
    x[0] = (-90.0f64).to_radians();
    x[4] = 0.3;
    x[7] = 0.28;
    let sample = TickSample {
        time: 1.0,
        x,
        command: Default::default(),
        contact: [false, false],
        ground_forces: [[0.0; 2]; 2],
        controller: ControllerId::PRIMARY,
        phase: 0,
        planner: None,
    };
    let (violations, lowest) = toe_violations(&model, &[sample]);
    assert_eq!(violations.len(), 1);
    assert!((lowest + 0.02).abs() < 1e-9, "{lowest}");
}

#[test]
fn the_apex_map_restarted_at_an_apex_steps_like_the_continuing_run() {
    // An apex can come the instant a toe leaves the ground, the toe still in
    // its dent; a restart from that state must not touch down again at
    // once. Footholds of each step, restarted at its start apex, against the
    // continuing run (ticks fall on a different grid, so not bit for bit).
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let firmware = FirmwareConfig::default();
    let mut cases = Cases(0xA9E7_0001);
    let (mut compared, mut outliers) = (0, 0);
    let mut spreads = Vec::new();
    for _ in 0..12 {
        let sequence: Vec<ControllerId> = (0..6)
            .filter_map(|_| ControllerId::new((cases.next() % 7) as u8).ok())
            .collect();
        let mut cl = ClosedLoop::new(
            model.clone(),
            Terrain::flat(),
            SimConfig::default(),
            &firmware,
            &start,
            sequence[0],
        );
        if let Some(fw) = cl.firmware() {
            for c in &sequence[1..] {
                fw.schedule_mut().push(*c).expect("short schedule");
            }
        }
        for _ in 0..sequence.len() {
            let Ok(step) = cl.run_step() else { break };
            let apex = canid_plant::ApexState::from_state(&step.start);
            let x0 = step.start[canid_shared::Coordinate::X1.index()];
            let Ok(again) = canid_host_sim::apex_map(
                &model,
                &SimConfig::default(),
                &firmware,
                step.controller,
                &apex,
            ) else {
                continue;
            };
            for leg in Leg::BOTH {
                let first = |s: &canid_host_sim::StepRecord, dx: f64| {
                    s.footholds
                        .iter()
                        .find(|f| f.leg == leg)
                        .map(|f| f.position[0] - dx)
                };
                if let (Some(a), Some(b)) = (first(&step, x0), first(&again, 0.0)) {
                    outliers += usize::from((a - b).abs() > 0.03);
                    compared += 1;
                    let mut sorted = [a, b];
                    sorted.sort_by(f64::total_cmp);
                    spreads.push((a - b).abs());
                }
            }
        }
    }
    spreads.sort_by(f64::total_cmp);
    let worst = spreads.last().copied().unwrap_or(0.0);
    let p95 = spreads[(spreads.len() - 1) * 95 / 100];
    eprintln!(
        "{compared} footholds: restarted apex map within {p95:.4} m of the continuing run (p95), {outliers} beyond 3 cm, worst {worst:.4} m"
    );
    assert!(compared > 80, "{compared} footholds");
    assert!(p95 < 0.01, "p95 {p95} m");
    // The section switches the controller at the apex instant, the
    // firmware at its first tick after it: where a toe is within a
    // millisecond of the ground at the apex, the two can differ (1 of 143
    // here). Without the dent kept at a restart, 3 of these 143 footholds
    // were beyond 3 cm, the worst 0.33 m off (a spurious touchdown).
    assert!(
        outliers * 50 <= compared,
        "{outliers} of {compared} beyond 3 cm"
    );
}

#[test]
fn a_toe_that_lifts_off_at_an_apex_and_lands_further_on_makes_a_foothold() {
    // fl-5 then rl+5 from u1: the front toe leaves the ground at step 1's
    // end apex and lands 10 cm further on 58 ms later, while its dent is
    // still kept. That touchdown is a foothold of step 2 (the planner must
    // see it: over a gap it is where the robot falls), not a return to the
    // dent it left.
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let firmware = FirmwareConfig::default();
    let mut cl = ClosedLoop::new(
        model,
        Terrain::flat(),
        SimConfig::default(),
        &firmware,
        &start,
        ControllerId::new(4).expect("fl-5"),
    );
    if let Some(fw) = cl.firmware() {
        fw.schedule_mut()
            .push(ControllerId::new(1).expect("rl+5"))
            .expect("short schedule");
    }
    let first = cl.run_step().expect("step 1");
    let second = cl.run_step().expect("step 2");
    let last_front_event = first
        .footholds
        .iter()
        .rfind(|f| f.leg == Leg::Front)
        .expect("a front stance in step 1");
    let front = second
        .footholds
        .iter()
        .find(|f| f.leg == Leg::Front)
        .expect("a front foothold in step 2");
    assert!(
        front.position[0] - last_front_event.position[0] > 0.05,
        "{front:?} after {last_front_event:?}"
    );
    assert!(!front.on_dent);
}

/// A liftoff followed by a touchdown of the same toe within
/// [`RETURN_WINDOW`].
#[derive(Debug, Clone)]
struct Return {
    scenario: String,
    leg: Leg,
    liftoff: f64,
    delay: f64,
    approach_velocity: f64,
    rose_clear: bool,
}

/// How soon after a liftoff a touchdown of the same toe counts as a
/// return, s.
const RETURN_WINDOW: f64 = 1e-3;

#[test]
fn no_liftoff_is_undone_by_rounding() {
    // Over u1, maneuver plans, random maneuver sequences, every triple of
    // maneuvers and gap runs: a toe that touches down again within 1 ms of
    // its liftoff really came back down. Precisely: it rose at least
    // LIFTOFF_CLEARANCE (1 um) above the surface it left and then met it
    // again, as the touchdown's `rose_clear` records. A micrometre is a
    // million times the rounding of a toe's height and a thousand times
    // the fast integrator's noise on it over the first microseconds; the
    // touchdowns that rounding decided came within 1e-12 s of the liftoff,
    // the toe still rising off the dent.
    let mut all = vec![scenarios::u1(40)];
    all.extend(scenarios::maneuvers(20));
    all.extend(scenarios::random_sequences(0x5EED_CA5E, 60, 12));
    all.extend(scenarios::triples(20));
    all.extend(scenarios::gaps(30));
    let (mut liftoffs, mut touchdowns, mut steps) = (0usize, 0usize, 0usize);
    let mut returns: Vec<Return> = Vec::new();
    for scenario in &all {
        let mut last_liftoff = [None::<f64>; 2];
        scenarios::run(scenarios::closed_loop(scenario), scenario, |cl, step| {
            if let Err(e) = step {
                assert_ne!(e.code(), "event_storm", "{}: {e}", scenario.name);
            } else {
                steps += 1;
            }
            for e in &cl.sim.contact_log {
                let i = e.leg.index();
                if !e.touchdown {
                    liftoffs += 1;
                    last_liftoff[i] = Some(e.time);
                    continue;
                }
                touchdowns += 1;
                if let Some(t) = last_liftoff[i].take() {
                    if e.time - t < RETURN_WINDOW {
                        returns.push(Return {
                            scenario: scenario.name.clone(),
                            leg: e.leg,
                            liftoff: t,
                            delay: e.time - t,
                            approach_velocity: e.approach_velocity,
                            rose_clear: e.rose_clear,
                        });
                    }
                }
            }
        });
    }
    let shortest = returns
        .iter()
        .map(|r| r.delay)
        .fold(f64::INFINITY, f64::min);
    let fastest = returns
        .iter()
        .map(|r| r.approach_velocity)
        .fold(0.0, f64::min);
    eprintln!(
        "{} runs, {steps} steps: {liftoffs} liftoffs, {touchdowns} touchdowns; {} touchdowns within 1 ms of the same toe's liftoff (shortest {shortest:.2e} s, approaching at up to {:.2e} m/s)",
        all.len(),
        returns.len(),
        -fastest
    );
    assert!(steps > 12000, "only {steps} steps");
    let undone: Vec<&Return> = returns.iter().filter(|r| !r.rose_clear).collect();
    if let Some(r) = undone.first() {
        panic!(
            "{} liftoffs undone without the toe rising clear; first: {} {} toe lifted off at t = {:.6} s and touched down {:.2e} s later",
            undone.len(),
            r.scenario,
            r.leg.name(),
            r.liftoff,
            r.delay
        );
    }
}

/// The worst excess of `|fx|` over `mu fy` at the contact ticks of `log`,
/// N, read from the trajectory.csv the run writes (its text, parsed back),
/// and how many contact ticks there were and how many of them had the
/// ground pulling (`fy < 0`: a toe about to lift off, within `LIFTOFF_PULL`;
/// friction carries nothing there, so those ticks count `|fx|` itself).
#[allow(clippy::expect_used)]
fn friction_excess(log: &[TickSample], mu: f64) -> (f64, usize, usize) {
    let csv = trajectory_csv(log);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .expect("a trajectory.csv column")
    };
    let legs = [
        (
            column("contact_rear"),
            column("ground_rear_x_N"),
            column("ground_rear_y_N"),
        ),
        (
            column("contact_front"),
            column("ground_front_x_N"),
            column("ground_front_y_N"),
        ),
    ];
    let (mut worst, mut ticks, mut pulling) = (f64::NEG_INFINITY, 0, 0);
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        let number = |k: usize| fields[k].parse::<f64>().expect("a number");
        for (contact, x, y) in legs {
            if fields[contact] == "1" {
                let (fx, fy) = (number(x), number(y));
                ticks += 1;
                if fy < 0.0 {
                    // The ground pulls, within LIFTOFF_PULL: Coulomb
                    // friction carries no horizontal force in tension, so
                    // the cone is `|fx| <= mu max(fy, 0)` there (the
                    // issue's `mu fy` would ask |fx| < 0).
                    pulling += 1;
                    assert!(
                        fy >= -canid_plant::simulation::LIFTOFF_PULL,
                        "the ground pulled {fy} N, beyond LIFTOFF_PULL"
                    );
                    worst = worst.max(fx.abs());
                } else {
                    worst = worst.max(fx.abs() - mu * fy);
                }
            }
        }
    }
    assert_eq!(
        ticks,
        log.iter().flat_map(|s| s.contact).filter(|c| *c).count()
    );
    (worst, ticks, pulling)
}

#[test]
fn friction_limits_the_ground_force_and_keeps_the_contact_invariants() {
    // u1 for 50 steps on floors of mu = 1.0, 0.6 and 0.5, and random
    // maneuver sequences at 0.6: at every contact tick the reported ground
    // force is within the friction cone, out of contact no toe is below the
    // surface, no transition moves the energy balance, and no run ends in
    // an event storm. Whether the robot keeps bounding is the firmware's
    // matter, and reported, not asserted.
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let model = Model::new(ModelParams::CANID);
    let mut cases = Cases(0xF41C_7103);
    let mut runs: Vec<(f64, Vec<ControllerId>, usize)> = [1.0, 0.6, 0.5]
        .iter()
        .map(|&mu| (mu, vec![ControllerId::PRIMARY], 50))
        .collect();
    for _ in 0..30 {
        let sequence = cases.sequence();
        let steps = sequence.len() + 12;
        runs.push((0.6, sequence, steps));
    }
    let (mut largest_jump, mut largest_burst, mut total_steps) = (0.0f64, 0u32, 0usize);
    for (case, (mu, sequence, steps)) in runs.iter().enumerate() {
        let config = SimConfig {
            friction_mu: Some(*mu),
            ..SimConfig::default()
        };
        let mut cl = ClosedLoop::new(
            model.clone(),
            Terrain::flat(),
            config,
            &FirmwareConfig::default(),
            &start,
            sequence[0],
        )
        .with_trajectory();
        if let Some(fw) = cl.firmware() {
            for c in &sequence[1..] {
                fw.schedule_mut().push(*c).expect("short schedule");
            }
        }
        let (mut bounded, mut fell, mut peak) = (0, None, 0.0f64);
        for _ in 0..*steps {
            match cl.run_step() {
                Ok(step) => {
                    bounded += 1;
                    peak = peak.max(step.max_friction_ratio);
                }
                Err(e) => {
                    assert_ne!(e.code(), "event_storm", "case {case} {sequence:?}: {e}");
                    fell = Some(e);
                    break;
                }
            }
        }
        total_steps += bounded;
        let log = cl.trajectory.take().expect("logged");
        let (excess, ticks, pulling) = friction_excess(&log, *mu);
        assert!(
            excess <= 1e-9,
            "case {case} mu {mu}: |fx| beyond mu fy by {excess:e} N ({pulling} ticks pulling)"
        );
        let (violations, lowest) = toe_violations(&model, &log);
        assert!(
            violations.is_empty(),
            "case {case} mu {mu}: {} ticks with a toe below the surface out of contact",
            violations.len()
        );
        largest_jump = largest_jump.max(cl.sim.state.largest_transition_energy_jump);
        largest_burst = largest_burst.max(cl.sim.state.largest_event_burst);
        if case < 3 {
            eprintln!(
                "u1 at mu {mu}: {bounded} of {steps} steps{}; {} slips over {:.3} m, peak |fx/fy| {peak:.3}, {ticks} contact ticks ({pulling} pulling), worst |fx| - mu fy {excess:.1e} N, lowest toe out of contact {lowest:.5} m",
                fell.map(|e| format!(" (fell: {e})")).unwrap_or_default(),
                cl.sim.state.slip_count,
                cl.sim.state.slip_distance,
            );
        }
    }
    eprintln!(
        "{} runs, {total_steps} steps with friction: largest event burst {largest_burst}, largest energy change at a transition {largest_jump:.2e} J",
        runs.len()
    );
    assert!(total_steps > 400, "only {total_steps} steps");
    // Measured 1.1e-13 J: a toe that sticks again is anchored at the
    // surface's rest point, the toe less the shear, which rounds at the
    // toe's world x (some metres here) to about 1e-15 m.
    assert!(
        largest_jump < 1e-12,
        "a transition changed the energy balance by {largest_jump:e} J"
    );
}
