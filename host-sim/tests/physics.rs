//! The physics is proven, not assumed: energy conservation through contact,
//! momentum conservation in flight, the equations of motion against a
//! finite-difference Lagrangian, the sign conventions of eq. (27), an
//! energy ledger that closes on every step of the closed loop, and Coulomb
//! friction that holds a toe below mu, lets it slide above and only ever
//! takes energy.

mod scenarios;

use canid_plant::integrator::Tolerances;
use canid_plant::ledger::Ledger;
use canid_plant::model::{split, Actuation, DiscreteState, State};
use canid_plant::simulation::{Advance, LegMode};
use canid_plant::{IntegratorKind, Leg, Model, SimConfig, Simulator, Terrain};
use canid_shared::{ModelParams, DOF};

fn conservative_params() -> ModelParams {
    ModelParams {
        c1: 0.0,
        c4: 0.0,
        c3: 0.0,
        c_ground: 0.0,
        ..ModelParams::CANID
    }
}

/// The reference integrator (DOPRI5) at 1e-11, no swing clearance and no
/// failure checks.
fn tight() -> SimConfig {
    SimConfig {
        tolerances: Tolerances {
            relative: 1e-11,
            absolute: 1e-13,
            ..Tolerances::TIGHT
        },
        swing_clearance: false,
        failure_checks: false,
        ..SimConfig::reference()
    }
}

/// The same with the fast path's integrator (ROS34PW2) at `relative`.
fn linearly_implicit(relative: f64) -> SimConfig {
    SimConfig {
        integrator: IntegratorKind::Ros34pw2,
        tolerances: Tolerances {
            relative,
            absolute: relative * 1e-2,
            ..Tolerances::TIGHT
        },
        ..tight()
    }
}

/// Legs straight down, body level, drifting forward and falling from 0.3 m:
/// a passive pronk with touchdowns and liftoffs of both legs. Unactuated legs
/// are free hinges, so the body slowly folds over them; the failure checks
/// are off so that the 2 s run goes on regardless (they are policy, not
/// physics: the ground acts on the toes only).
fn drop_state() -> State {
    let mut x = [0.0; 2 * DOF];
    x[0] = (-90.0f64).to_radians();
    x[1] = 0.0;
    x[2] = 0.0;
    x[3] = (-90.0f64).to_radians();
    x[4] = 0.3;
    x[5] = 0.3;
    x[6] = 0.0;
    x[7] = 0.6;
    x[8 + 6] = 0.02;
    x
}

/// Runs the passive drop for 2 s with `actuation` held and returns the worst
/// relative drift of the energy balance (model energy plus what liftoffs
/// released, less the 4-bar's work: the energy ledger's residual), or why
/// the run stopped.
fn passive_drop_drift(sim: &mut Simulator, actuation: &Actuation) -> Result<f64, String> {
    sim.open_ledger();
    let e0 = sim.energy_with_released();
    let mut worst: f64 = 0.0;
    let mut t_end = 0.0;
    while sim.state.time < 2.0 {
        t_end = (t_end + 1e-3_f64).min(2.0);
        loop {
            match sim.advance(t_end, actuation) {
                Ok(Advance::Reached) => break,
                Ok(_) => continue,
                Err(e) => return Err(format!("passive hop failed at t = {}: {e}", sim.state.time)),
            }
        }
        let residual = sim.ledger_residual().unwrap_or(f64::NAN);
        worst = worst.max((residual / e0).abs());
    }
    Ok(worst)
}

#[test]
fn energy_is_conserved_through_touchdowns_and_liftoffs() {
    let model = Model::new(conservative_params());
    let mut sim = Simulator::new(model, Terrain::flat(), tight(), 0.0, drop_state());
    let worst = passive_drop_drift(&mut sim, &Actuation::default()).expect("2 s of hopping");
    let touchdowns = sim.contact_log.iter().filter(|e| e.touchdown).count();
    let liftoffs = sim.contact_log.len() - touchdowns;
    eprintln!(
        "energy: {touchdowns} touchdowns, {liftoffs} liftoffs, {:.3e} J released at liftoffs, worst relative drift {worst:.2e}",
        sim.state.released_ground_energy
    );
    assert!(
        touchdowns >= 4 && liftoffs >= 3,
        "{touchdowns} touchdowns, {liftoffs} liftoffs"
    );
    assert!(
        sim.state.released_ground_energy > 0.0,
        "liftoffs released no ground energy"
    );
    // Measured 2.59e-10 (README); the bound about ten times that.
    assert!(worst < 3e-9, "relative energy drift {worst:e}");
}

#[test]
fn the_linearly_implicit_integrator_conserves_energy_through_contacts_too() {
    // ROS34PW2 (the fast path's method) on the passive drop, at 1e-9 and
    // at the fast path's own tolerance (what the default trades).
    let mut worst = [0.0; 2];
    for (k, relative) in [1e-9, 1e-4].into_iter().enumerate() {
        let model = Model::new(conservative_params());
        let mut sim = Simulator::new(
            model,
            Terrain::flat(),
            linearly_implicit(relative),
            0.0,
            drop_state(),
        );
        worst[k] = passive_drop_drift(&mut sim, &Actuation::default()).expect("2 s of hopping");
        let touchdowns = sim.contact_log.iter().filter(|e| e.touchdown).count();
        assert!(touchdowns >= 4, "{touchdowns} touchdowns");
        eprintln!(
            "ROS34PW2 at {relative:e}: {touchdowns} touchdowns, worst relative energy drift {:.2e}",
            worst[k]
        );
    }
    // Measured 5.62e-8 and 3.92e-3 (README); the bounds about ten times
    // those.
    assert!(worst[0] < 6e-7, "relative energy drift {:e}", worst[0]);
    assert!(worst[1] < 4e-2, "relative energy drift {:e}", worst[1]);
}

#[test]
fn energy_balances_with_the_4_bar_retracting_and_extending_the_legs() {
    // The same passive drop with the 4-bar on: touchdown targets 1 deg from
    // where the legs start, so each leg starts extended and the linkage
    // retracts it in swing once the passive leg has swung 3 deg away, and
    // extends it again when the leg swings back, each a 20 ms ramp. Its
    // work, the leg force times the rest length's rate, is the ledger's.
    let model = Model::new(conservative_params());
    let config = SimConfig {
        swing_clearance: true,
        ..tight()
    };
    let mut sim = Simulator::new(model, Terrain::flat(), config, 0.0, drop_state());
    let targets = Actuation {
        leg_targets: [(-89.0f64).to_radians(); 2],
        ..Actuation::default()
    };
    let worst = passive_drop_drift(&mut sim, &targets).expect("2 s of hopping");
    let touchdowns = sim.contact_log.iter().filter(|e| e.touchdown).count();
    let ledger = sim.state.ledger.unwrap_or_default();
    eprintln!(
        "energy with the 4-bar: {touchdowns} touchdowns, {:.3e} J of linkage work, worst relative drift {worst:.2e}",
        ledger.retraction
    );
    assert!(touchdowns >= 4, "{touchdowns} touchdowns");
    assert!(
        ledger.retraction.abs() > 1e-3,
        "the 4-bar never moved (work {:e} J)",
        ledger.retraction
    );
    // The ramp's work is integrated with the motion: the balance holds as
    // tightly as without the 4-bar (its instant switch's booked jumps held
    // it to 4.9e-9 only). Measured 4.8e-10; the bound about ten times that.
    assert!(worst < 5e-9, "relative energy drift {worst:e}");
}

#[test]
fn horizontal_momentum_is_conserved_in_flight_with_internal_torques() {
    let model = Model::new(ModelParams::CANID);
    let mut x = drop_state();
    x[7] = 2.0; // high enough to stay in flight
    x[8 + 7] = 0.0;
    let mut sim = Simulator::new(model.clone(), Terrain::flat(), tight(), 0.0, x);
    let momentum = |s: &State| {
        let (q, qd) = split(s);
        model.kinematics.com_velocity(&q, &qd)[0] * model.params.total_mass()
    };
    let p0 = momentum(&sim.state.x);
    let torques = Actuation {
        rear_hip: 3.0,
        front_hip: -2.0,
        spine: 1.5,
        leg_targets: [0.0; 2],
    };
    let mut worst: f64 = 0.0;
    for k in 1..=300 {
        let r = sim.advance(k as f64 * 1e-3, &torques).expect("flight");
        assert_eq!(r, Advance::Reached, "left flight");
        worst = worst.max((momentum(&sim.state.x) - p0).abs());
    }
    assert!(sim.state.legs.iter().all(|m| !m.in_contact()));
    eprintln!(
        "momentum in flight: worst relative drift {:.2e}",
        worst / p0.abs()
    );
    // Measured 2.7e-13; the bound about ten times that.
    assert!(worst < 3e-12 * p0.abs(), "momentum drift {worst:e} of {p0}");
}

/// Kinetic and potential energy as the Lagrangian sees them.
fn lagrangian_parts(model: &Model, q: &[f64; DOF], qd: &[f64; DOF]) -> (f64, f64) {
    let kinetic = model.kinematics.kinetic_energy(q, qd);
    let mut x = [0.0; 2 * DOF];
    x[..DOF].copy_from_slice(q);
    x[DOF..].copy_from_slice(qd);
    (
        kinetic,
        model.energy(&x, &DiscreteState::flight(&model.params)) - kinetic,
    )
}

#[test]
fn equations_of_motion_agree_with_a_finite_difference_lagrangian() {
    // Conservative, free flight: M qdd = dT/dq - dV/dq - Mdot qd.
    let model = Model::new(conservative_params());
    let q = [-1.3, 0.12, -0.07, -1.9, 0.285, 0.31, 0.2, 0.33];
    let qd = [4.0, -0.8, 1.3, -2.5, 0.6, -0.4, 2.1, -0.7];
    let (m, h, _) = model.forces(
        &q,
        &qd,
        &Actuation::default(),
        &DiscreteState::flight(&model.params),
    );
    let t = |q: &[f64; DOF], qd: &[f64; DOF]| lagrangian_parts(&model, q, qd).0;
    let v = |q: &[f64; DOF]| lagrangian_parts(&model, q, &[0.0; DOF]).1;
    let unit =
        |i: usize, s: f64| -> [f64; DOF] { core::array::from_fn(|k| if k == i { s } else { 0.0 }) };
    let add =
        |a: &[f64; DOF], b: &[f64; DOF]| -> [f64; DOF] { core::array::from_fn(|k| a[k] + b[k]) };
    // M_ij = d2T / dqd_i dqd_j (T is quadratic in qd: central differences are exact).
    let d = 1e-3;
    for i in 0..DOF {
        for j in 0..DOF {
            let f = |si: f64, sj: f64| t(&q, &add(&add(&qd, &unit(i, si)), &unit(j, sj)));
            let fd = (f(d, d) - f(d, -d) - f(-d, d) + f(-d, -d)) / (4.0 * d * d);
            assert!(
                (fd - m[i][j]).abs() < 1e-7,
                "M[{i}][{j}] = {} vs {fd}",
                m[i][j]
            );
        }
    }
    // dT/dqd by differences in qd, then its derivative along qd in q (Mdot qd).
    let momentum = |q: &[f64; DOF]| -> [f64; DOF] {
        core::array::from_fn(|i| {
            (t(q, &add(&qd, &unit(i, d))) - t(q, &add(&qd, &unit(i, -d)))) / (2.0 * d)
        })
    };
    let e = 1e-6;
    let shifted = |s: f64| -> [f64; DOF] { core::array::from_fn(|k| q[k] + s * qd[k]) };
    let (pp, pm) = (momentum(&shifted(e)), momentum(&shifted(-e)));
    for i in 0..DOF {
        let mdot_qd = (pp[i] - pm[i]) / (2.0 * e);
        let dt_dq = (t(&add(&q, &unit(i, e)), &qd) - t(&add(&q, &unit(i, -e)), &qd)) / (2.0 * e);
        let dv_dq = (v(&add(&q, &unit(i, e))) - v(&add(&q, &unit(i, -e)))) / (2.0 * e);
        let expected = dt_dq - dv_dq - mdot_qd;
        let scale = expected.abs().max(1.0);
        assert!(
            (h[i] - expected).abs() < 1e-5 * scale,
            "Q[{i}] = {} vs Lagrangian {expected}",
            h[i]
        );
    }
}

#[test]
fn rear_stance_ground_force_points_along_th_f() {
    use canid_firmware::FirmwareConfig;
    use canid_host_sim::closed_loop::ClosedLoop;
    use canid_shared::ControllerId;
    let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
    let mut cl = ClosedLoop::new(
        Model::new(ModelParams::CANID),
        Terrain::flat(),
        SimConfig::default(),
        &FirmwareConfig::default(),
        &start,
        ControllerId::PRIMARY,
    )
    .with_trajectory();
    for _ in 0..3 {
        cl.run_step().expect("u1 bounds");
    }
    // The simulated ground force on the rear toe in rear single stance, as
    // the simulator computes it (eqs. 16-17), at every tick.
    let log = cl.trajectory.take().expect("logged");
    let (mut sum_w, mut sum_wa, mut n) = (0.0, 0.0, 0);
    let mut worst: f64 = 0.0;
    let weight = cl.sim.model.params.total_mass() * cl.sim.model.params.gravity;
    for s in log.iter().filter(|s| s.contact == [true, false]) {
        let [fx, fy] = s.ground_forces[0];
        // Where the toe carries real load (over a quarter of body weight).
        if fy > 0.25 * weight {
            let angle = fy.atan2(fx).to_degrees();
            sum_w += fy;
            sum_wa += fy * angle;
            worst = worst.max((angle - 86.0).abs());
            n += 1;
        }
    }
    assert!(n > 10, "only {n} loaded rear-stance ticks");
    let mean = sum_wa / sum_w;
    eprintln!("rear stance: load-weighted force direction {mean:.3} deg, worst {worst:.2} deg off, {n} ticks");
    assert!(
        (mean - 86.0).abs() < 1.0,
        "mean ground force direction {mean} deg"
    );
    assert!(worst < 5.0, "a loaded tick {worst} deg off th_f");
}

/// Random-looking but fixed states across the workspace of the model.
fn sample_states() -> Vec<([f64; DOF], [f64; DOF])> {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..50)
        .map(|_| {
            let q = [
                -1.6 + 0.9 * next(),
                0.4 * next(),
                0.4 * next(),
                -1.6 + 0.9 * next(),
                0.27 + 0.05 * next(),
                0.27 + 0.05 * next(),
                2.0 * next(),
                0.3 + 0.1 * next(),
            ];
            let qd = core::array::from_fn(|i| 4.0 * next() + if i == 6 { 2.0 } else { 0.0 });
            (q, qd)
        })
        .collect()
}

#[test]
fn the_mass_matrix_gives_the_point_masses_kinetic_energy_exactly() {
    // T = 1/2 qd^T M qd for every qd: M against the generic point-mass
    // kinematics (positions and velocities of shared::kinematics), to rounding.
    let model = Model::new(ModelParams::CANID);
    for (q, qd) in sample_states() {
        let m = model.mass_matrix(&q);
        let v = nalgebra::SVector::<f64, DOF>::from(qd);
        let quadratic = 0.5 * (v.transpose() * m * v)[(0, 0)];
        let kinetic = model.kinematics.kinetic_energy(&q, &qd);
        assert!(
            (quadratic - kinetic).abs() < 1e-12 * kinetic.max(1.0),
            "{quadratic} vs {kinetic}"
        );
    }
}

#[test]
fn velocity_product_forces_satisfy_the_coriolis_power_identity() {
    // With gravity, springs and damping off, Q is the velocity-product force,
    // and qd^T Q = -1/2 qd^T Mdot qd (the skew symmetry of Mdot - 2C).
    let model = Model::new(ModelParams {
        gravity: 0.0,
        k1: 0.0,
        k4: 0.0,
        k3: 0.0,
        ..conservative_params()
    });
    let flight = DiscreteState::flight(&model.params);
    for (q, qd) in sample_states() {
        let (_, h, _) = model.forces(&q, &qd, &Actuation::default(), &flight);
        let e = 1e-6;
        let shifted = |s: f64| -> [f64; DOF] { core::array::from_fn(|k| q[k] + s * qd[k]) };
        let mdot = (model.mass_matrix(&shifted(e)) - model.mass_matrix(&shifted(-e))) / (2.0 * e);
        let v = nalgebra::SVector::<f64, DOF>::from(qd);
        let expected = -0.5 * (v.transpose() * mdot * v)[(0, 0)];
        let power: f64 = qd.iter().zip(&h).map(|(a, b)| a * b).sum();
        assert!(
            (power - expected).abs() < 1e-7 * expected.abs().max(1.0),
            "qd.Q = {power} vs {expected}"
        );
    }
}

#[test]
fn toe_forces_do_the_virtual_work_of_the_toe_velocities() {
    // qd . (J^T f) = f . v_toe for both toes, with v_toe from the generic
    // kinematics: the ground forces enter the equations at the right place.
    let model = Model::new(conservative_params());
    for (q, qd) in sample_states() {
        let mut anchored = DiscreteState::flight(&model.params);
        anchored.anchors = [Some([q[6] + 0.2, -0.01]), Some([q[6] + 0.5, 0.02])];
        let flight = DiscreteState::flight(&model.params);
        let off = Actuation::default();
        let (_, with, forces) = model.forces(&q, &qd, &off, &anchored);
        let (_, without, _) = model.forces(&q, &qd, &off, &flight);
        let power: f64 = (0..DOF).map(|k| qd[k] * (with[k] - without[k])).sum();
        let expected: f64 = canid_plant::Leg::BOTH
            .iter()
            .map(|&leg| {
                let v = model.toe_velocity(leg, &q, &qd);
                let f = forces[leg.index()];
                f[0] * v[0] + f[1] * v[1]
            })
            .sum();
        assert!(
            (power - expected).abs() < 1e-9 * expected.abs().max(1.0),
            "{power} vs {expected}"
        );
    }
}

/// The worst relative residual of the energy ledger over the steps of
/// `runs` simulated with `config` (each step's residual against the size of
/// its flows, [`Ledger::flows`]), and the steps seen, with the per-step sums
/// of dE, motors, 4-bar, dampers, ground and friction added to `totals`;
/// panics at a step where friction gave energy, or at a
/// step whose residual is beyond `bound` or that gained energy no actuator
/// supplied.
#[allow(clippy::expect_used)]
fn ledger_over(
    runs: &[scenarios::Scenario],
    config: SimConfig,
    bound: f64,
    totals: &mut [f64; 6],
) -> (f64, usize) {
    let (mut worst, mut steps) = (0.0f64, 0usize);
    for scenario in runs {
        let cl = scenarios::closed_loop_with(scenario, config).with_ledger();
        let mut before: Option<(Ledger, f64)> = None;
        let mut k = 0;
        scenarios::run(cl, scenario, |cl, step| {
            k += 1;
            let ledger = cl.sim.state.ledger.expect("opened");
            let energy = cl.sim.mechanical_energy();
            // The first tick settles the start's linkages and opens the
            // ledger again there: its first step runs from that energy.
            let (earlier, earlier_energy) =
                before.unwrap_or((Ledger::opened_at(ledger.start_energy), ledger.start_energy));
            let this: Ledger = ledger.since(&earlier, earlier_energy);
            before = Some((ledger, energy));
            if step.is_err() {
                return;
            }
            steps += 1;
            let residual = this.residual(energy);
            let relative = residual / this.flows();
            worst = worst.max(relative.abs());
            for (sum, v) in totals.iter_mut().zip([
                energy - this.start_energy,
                this.motors,
                this.retraction,
                this.damped,
                this.released,
                this.friction,
            ]) {
                *sum += v;
            }
            assert!(
                this.friction >= 0.0,
                "{} step {k}: friction gave {:.3e} J",
                scenario.name,
                -this.friction
            );
            // What the energy gained beyond the actuators' work is what
            // the dissipation gave back: nothing, beyond the residual.
            let gained = energy - this.start_energy - this.motors - this.retraction;
            assert!(
                gained <= residual.abs() + 1e-12,
                "{} step {k}: gained {gained:.3e} J beyond the actuators' work",
                scenario.name
            );
            assert!(
                relative.abs() <= bound,
                "{} step {k}: residual {residual:.3e} J of {:.3} J ({relative:.2e}): {this:?}",
                scenario.name,
                this.flows()
            );
        });
    }
    (worst, steps)
}

#[test]
fn the_energy_ledger_closes_on_every_step() {
    // The closed loop (the firmware in-process, as bound runs it): the
    // change of mechanical energy over each apex-to-apex step against the
    // motors' and the 4-bar's work, the dampers' dissipation and the ground
    // energy left at liftoffs, on u1, on maneuvers and on gap runs. With
    // the reference integrator the ledger closes to 1e-9 of the step's
    // flows; with the fast path's (ROS34PW2 at 1e-4) what remains is that
    // integrator's own error in energy, within 1e-4.
    let groups = [
        ("u1", vec![scenarios::u1(30)]),
        ("maneuvers", scenarios::maneuvers(15)),
        ("gap runs", scenarios::gaps(25)),
    ];
    for (config, bound, label) in [
        (SimConfig::reference(), 1e-9, "reference"),
        (SimConfig::default(), 1e-4, "fast path"),
    ] {
        for (name, runs) in &groups {
            let mut totals = [0.0; 6];
            let (worst, steps) = ledger_over(runs, config, bound, &mut totals);
            let n = steps as f64;
            eprintln!(
                "{label}, {name}: {steps} steps; per step dE {:+.3} J, motors {:.3} J, 4-bar {:.3} J, dampers {:.3} J, ground {:.4} J; worst relative residual {worst:.1e}",
                totals[0] / n,
                totals[1] / n,
                totals[2] / n,
                totals[3] / n,
                totals[4] / n
            );
            assert!(steps >= runs.len() * 5, "{name}: only {steps} steps");
        }
    }
}

#[test]
fn the_ledger_changes_no_trajectory() {
    // The ledger only reads the integration: the same states to the bit,
    // with the fast integrator and with the reference.
    for config in [SimConfig::default(), SimConfig::reference()] {
        let start = canid_host_sim::cycles::committed_u1().expect("committed limit cycle");
        let run = |ledger: bool| {
            let mut cl = canid_host_sim::ClosedLoop::new(
                Model::new(ModelParams::CANID),
                Terrain::flat(),
                config,
                &canid_firmware::FirmwareConfig::default(),
                &start,
                canid_shared::ControllerId::PRIMARY,
            );
            if ledger {
                cl = cl.with_ledger();
            }
            (0..3)
                .map(|_| cl.run_step().expect("u1 bounds").end)
                .collect::<Vec<_>>()
        };
        assert_eq!(run(false), run(true));
    }
}

/// Both legs straight down on flat ground, 0.5 mm above it at the start.
fn standing_state() -> State {
    let mut x = [0.0; 2 * DOF];
    x[0] = (-90.0f64).to_radians();
    x[3] = (-90.0f64).to_radians();
    x[4] = 0.3;
    x[5] = 0.3;
    x[7] = 0.3005;
    x
}

/// One control tick of the pushed stand: time, state, ground forces and
/// leg modes.
struct StandTick {
    time: f64,
    x: State,
    forces: [[f64; 2]; 2],
    legs: [LegMode; 2],
}

/// The robot standing on both legs, a PD at 1 kHz holding the front leg
/// vertical (100 N m/rad, 2 N m s/rad on th4) and the spine straight (200,
/// 4), while the rear hip pushes its leg forward with a torque that grows
/// at 10 N m/s from 0.5 s to 1 s, then holds 5 N m, for 1.5 s. With the rear
/// leg vertical, the rear toe's horizontal ground force is that torque over
/// the leg's length, backwards (-5/0.28 N at the end), the front toe's the
/// opposite; each carries about half the weight. The 4-bar and the failure
/// checks are off. An error says why the stand failed.
fn pushed_stand(friction_mu: Option<f64>) -> Result<(Simulator, Vec<StandTick>), String> {
    let config = SimConfig {
        swing_clearance: false,
        failure_checks: false,
        friction_mu,
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(
        Model::new(ModelParams::CANID),
        Terrain::flat(),
        config,
        0.0,
        standing_state(),
    );
    sim.open_ledger();
    let mut log = Vec::new();
    for k in 1..=1500 {
        let t = f64::from(k) * 1e-3;
        let x = sim.state.x;
        let push = 10.0 * (t - 0.5).clamp(0.0, 0.5);
        let actuation = Actuation {
            rear_hip: push,
            front_hip: 100.0 * ((-90.0f64).to_radians() - x[3]) - 2.0 * x[DOF + 3],
            spine: -200.0 * (x[2] - x[1]) - 4.0 * (x[DOF + 2] - x[DOF + 1]),
            leg_targets: [x[0], x[3]],
        };
        loop {
            match sim.advance(t, &actuation) {
                Ok(Advance::Reached) => break,
                Ok(_) => continue,
                Err(e) => return Err(format!("the stand failed at t = {}: {e}", sim.state.time)),
            }
        }
        log.push(StandTick {
            time: sim.state.time,
            x: sim.state.x,
            forces: sim.ground_forces(),
            legs: sim.state.legs,
        });
    }
    Ok((sim, log))
}

fn sliding(mode: &LegMode) -> bool {
    matches!(mode, LegMode::Stance { slip: Some(_), .. })
}

#[test]
fn a_toe_on_a_ramp_of_forces_sticks_below_mu_and_slides_above() {
    let (_, frictionless) = pushed_stand(None).expect("the frictionless stand");
    let ratio = |t: &StandTick, i: usize| t.forces[i][0].abs() / t.forces[i][1];
    let peak = frictionless
        .iter()
        .flat_map(|t| [ratio(t, 0), ratio(t, 1)])
        .fold(0.0, f64::max);
    // Above the ramp's peak the floor holds: nothing changes, to the bit
    // (the friction guards watch and never fire).
    let (held, log) = pushed_stand(Some(1.5 * peak)).expect("the held stand");
    assert_eq!(held.state.slip_count, 0);
    assert!(log.iter().zip(&frictionless).all(|(a, b)| a.x == b.x));
    // Below it: the run is the frictionless one until a toe's |fx| / fy
    // reaches mu, and that toe starts to slide there.
    let mu = 0.3;
    let (slid, log) = pushed_stand(Some(mu)).expect("the stand on mu = 0.3");
    let reached = frictionless
        .iter()
        .position(|t| ratio(t, 0) >= mu || ratio(t, 1) >= mu)
        .expect("the ramp reaches mu");
    let leg = usize::from(ratio(&frictionless[reached], 1) >= mu);
    let first_slip = log
        .iter()
        .position(|t| t.legs.iter().any(sliding))
        .expect("a slip");
    assert!(
        log[..reached]
            .iter()
            .zip(&frictionless)
            .all(|(a, b)| a.x == b.x),
        "the runs part before the friction limit"
    );
    assert_eq!(
        first_slip, reached,
        "the slip begins where |fx| reaches mu fy"
    );
    let LegMode::Stance {
        slip: Some(s),
        anchor,
        ..
    } = log[first_slip].legs[leg]
    else {
        panic!("the {leg} toe reached mu first but does not slide");
    };
    let before = &frictionless[reached - 1];
    assert!(ratio(before, leg) < mu && s.began > before.time && s.began <= log[reached].time);
    // The force keeps its direction, and the toe slides against it, the
    // foothold moving with it; while it slides |fx| = mu fy.
    assert_eq!(s.sign, frictionless[reached].forces[leg][0].signum());
    let slide_end = log[first_slip..]
        .iter()
        .position(|t| !sliding(&t.legs[leg]))
        .map_or(log.len(), |k| first_slip + k);
    // The foothold is the surface's rest point: the toe less the surface's
    // shear under it.
    let last = &log[slide_end - 1];
    let moved = match last.legs[leg] {
        LegMode::Stance {
            slip: Some(now), ..
        } => {
            let toe = slid.model.toe_position(Leg::BOTH[leg], &split(&last.x).0);
            let shear = now.surface.at(last.time).shear(toe[1] - anchor[1]);
            toe[0] - shear - now.from
        }
        _ => 0.0,
    };
    assert!(
        -s.sign * moved > 1e-3,
        "the toe slid {moved:.2e} m against a force of sign {}",
        s.sign
    );
    for t in &log[first_slip..slide_end] {
        let [fx, fy] = t.forces[leg];
        assert!(
            (fx.abs() - mu * fy).abs() <= 1e-12 * fy || fx == 0.0,
            "t = {}: fx {fx}, fy {fy}",
            t.time
        );
    }
    let lead = &frictionless[reached];
    eprintln!(
        "pushed stand: frictionless peak |fx|/fy {peak:.3}; at mu = {mu} the {} toe slides from t = {:.4} s (|fx|/fy {:.3} at the tick before, {:.3} at the tick after), {:.1} mm in {:.0} ms; {} slips in all",
        Leg::BOTH[leg].name(),
        s.began,
        ratio(before, leg),
        ratio(lead, leg),
        -s.sign * moved * 1e3,
        (log[slide_end - 1].time - s.began) * 1e3,
        slid.state.slip_count
    );
}

#[test]
fn friction_only_takes_energy_and_the_balance_still_closes() {
    // The passive drop with every damper off, the ground's too, on a floor
    // of mu = 0.3: the unactuated legs splay as the body folds over them,
    // the toes slide, and friction is the only way out for the energy. The
    // ledger's friction term is what went: never negative, never falling,
    // and the balance closes as tightly as without friction.
    let model = Model::new(conservative_params());
    let config = SimConfig {
        friction_mu: Some(0.3),
        ..tight()
    };
    let mut sim = Simulator::new(model, Terrain::flat(), config, 0.0, drop_state());
    sim.open_ledger();
    let e0 = sim.energy_with_released();
    let (mut worst, mut last_friction) = (0.0f64, 0.0);
    for k in 1..=2000 {
        let t = f64::from(k) * 1e-3;
        loop {
            match sim.advance(t, &Actuation::default()) {
                Ok(Advance::Reached) => break,
                Ok(_) => continue,
                Err(e) => panic!("the drop failed at t = {}: {e}", sim.state.time),
            }
        }
        let ledger = sim.state.ledger.expect("opened");
        assert!(
            ledger.friction >= last_friction,
            "t = {t}: friction gave {:.3e} J back",
            last_friction - ledger.friction
        );
        last_friction = ledger.friction;
        worst = worst.max((sim.ledger_residual().unwrap_or(f64::NAN) / e0).abs());
    }
    let ledger = sim.state.ledger.expect("opened");
    eprintln!(
        "friction, undamped: {} slips over {:.3} m, friction took {:.3} J of {e0:.3} J, worst relative residual {worst:.2e}, largest transition jump {:.2e} J",
        sim.state.slip_count,
        sim.state.slip_distance,
        ledger.friction,
        sim.state.largest_transition_energy_jump
    );
    assert!(sim.state.slip_count > 10, "{} slips", sim.state.slip_count);
    assert!(ledger.friction > 1.0, "friction took {} J", ledger.friction);
    assert_eq!(ledger.damped, 0.0);
    // Measured 3.0e-10, as without friction (2.6e-10); the bound about ten
    // times that.
    assert!(worst < 3e-9, "relative residual {worst:e}");
}

#[test]
fn the_energy_ledger_closes_with_friction() {
    // u1 and the maneuver plans on floors of mu = 1.0 and 0.6, the
    // reference and the fast path: friction's share is booked, never
    // negative, and every step closes as tightly as without friction.
    let groups = [
        ("u1", vec![scenarios::u1(30)]),
        ("maneuvers", scenarios::maneuvers(15)),
    ];
    for mu in [1.0, 0.6] {
        for (config, bound, label) in [
            (SimConfig::reference(), 1e-9, "reference"),
            (SimConfig::default(), 1e-4, "fast path"),
        ] {
            let config = SimConfig {
                friction_mu: Some(mu),
                ..config
            };
            for (name, runs) in &groups {
                let mut totals = [0.0; 6];
                let (worst, steps) = ledger_over(runs, config, bound, &mut totals);
                let n = steps as f64;
                eprintln!(
                    "mu {mu}, {label}, {name}: {steps} steps; per step dE {:+.3} J, motors {:.3} J, 4-bar {:.3} J, dampers {:.3} J, ground {:.4} J, friction {:.3} J; worst relative residual {worst:.1e}",
                    totals[0] / n,
                    totals[1] / n,
                    totals[2] / n,
                    totals[3] / n,
                    totals[4] / n,
                    totals[5] / n
                );
                assert!(steps >= runs.len() * 5, "{name}: only {steps} steps");
                assert!(totals[5] > 0.0, "{name}: no friction at mu {mu}");
            }
        }
    }
}
