//! The 4-DOF model's physics, proven as the 8-DOF's is: energy through the
//! hybrid events (conserved when passive, balanced against the dampers and
//! the motor when not), momentum in flight, angular momentum about the
//! stance toe, the equations of motion against a finite-difference
//! Lagrangian, the paper's coordinates, and the signs of the servo.

use canid_mesh_tables::four_dof::control::{Controller, PitchServo};
use canid_mesh_tables::four_dof::model::{
    from_paper_coordinates, join, paper_coordinates, paper_state, split, Anchors, BodyPoint,
    Coordinates, Leg, Model, Params, State, DOF, TH2, TH3, X1, Y1,
};
use canid_mesh_tables::four_dof::nominal::{NOMINAL, NOMINAL_GUESS};
use canid_mesh_tables::four_dof::section::{from_section, StepMap};
use canid_mesh_tables::four_dof::simulation::{Advance, Failure, SimConfig, Simulator};
use canid_plant::integrator::Tolerances;
use canid_plant::Terrain;

/// The paper's robot under the nominal controller at the nominal apex.
fn nominal_sim(servo: PitchServo, config: SimConfig) -> Simulator {
    let model = StepMap::paper().model;
    let start = from_section(&NOMINAL_GUESS, 0.0);
    Simulator::at_apex(model, servo, NOMINAL, Terrain::flat(), config, start)
}

fn tight() -> SimConfig {
    SimConfig {
        tolerances: Tolerances {
            relative: 1e-11,
            absolute: 1e-13,
            ..Tolerances::default()
        },
        failure_checks: false,
        ..SimConfig::default()
    }
}

const OFF: PitchServo = PitchServo { kp: 0.0, kd: 0.0 };

/// Legs straight down, body level, falling from 0.4 m with a little forward
/// drift and pitch rate: a passive pronk whose legs land and leave at
/// different times.
fn drop_state() -> State {
    [0.0, 0.4, 0.0, 0.0, 0.05, 0.0, 0.3, -0.2]
}

fn straight_down() -> Controller {
    Controller {
        rear_touchdown: -90f64.to_radians(),
        front_touchdown: -90f64.to_radians(),
        ..NOMINAL
    }
}

/// Runs `sim` to `end` in 1 ms slices, calling `each` after every slice;
/// counts touchdowns and liftoffs.
fn run(
    sim: &mut Simulator,
    end: f64,
    mut each: impl FnMut(&Simulator),
) -> Result<(usize, usize), Failure> {
    let (mut touchdowns, mut liftoffs) = (0, 0);
    while sim.state.time < end - 1e-12 {
        let t = (sim.state.time + 1e-3).min(end);
        loop {
            let before = sim.anchors();
            match sim.advance(t)? {
                Advance::Reached => break,
                _ => {
                    let after = sim.anchors();
                    for i in 0..2 {
                        match (before[i].is_some(), after[i].is_some()) {
                            (false, true) => touchdowns += 1,
                            (true, false) => liftoffs += 1,
                            _ => {}
                        }
                    }
                }
            }
        }
        each(sim);
    }
    Ok((touchdowns, liftoffs))
}

#[test]
fn passive_energy_is_conserved_through_touchdowns_and_liftoffs() {
    let model = Model::new(Params::PAPER.undamped());
    let mut sim = Simulator::at_apex(
        model,
        OFF,
        straight_down(),
        Terrain::flat(),
        tight(),
        drop_state(),
    );
    let e0 = sim.energy_balance();
    let mut worst: f64 = 0.0;
    let (touchdowns, liftoffs) = run(&mut sim, 2.0, |s| {
        worst = worst.max(((s.energy_balance() - e0) / e0).abs());
    })
    .expect("a passive pronk");
    eprintln!(
        "{touchdowns} touchdowns, {liftoffs} liftoffs, released {:.2e} J, worst drift {worst:.2e} of {e0:.3} J",
        sim.state.released_energy
    );
    assert!(
        touchdowns >= 6 && liftoffs >= 5,
        "{touchdowns} touchdowns, {liftoffs} liftoffs"
    );
    // Undamped legs leave at their rest length: nothing to release.
    assert!(sim.state.released_energy.abs() < 1e-9 * e0);
    assert_eq!(sim.state.actuator_work, 0.0);
    assert!(worst < 1e-8, "relative energy drift {worst:e}");
}

#[test]
fn energy_balances_against_the_dampers_and_the_motor_over_a_bound() {
    let mut sim = nominal_sim(
        PitchServo::PAPER,
        SimConfig {
            tolerances: tight().tolerances,
            ..SimConfig::default()
        },
    );
    let e0 = sim.energy_balance();
    for _ in 0..5 {
        sim.step(NOMINAL).expect("the nominal bound");
    }
    let s = &sim.state;
    eprintln!(
        "5 steps: motor {:.3} J, dampers {:.3} J, released {:.3} J",
        s.actuator_work, s.dissipated_energy, s.released_energy
    );
    assert!(s.actuator_work > 1.0 && s.dissipated_energy > 1.0 && s.released_energy > 0.0);
    let scale = e0.abs() + s.actuator_work;
    let drift = (sim.energy_balance() - e0).abs() / scale;
    assert!(drift < 1e-8, "energy balance off by {drift:e} of {scale} J");
}

fn com_momenta(model: &Model, x: &State) -> (f64, f64) {
    let (z, zd) = split(x);
    let p = &model.params;
    let (com, v) = model.com(&z, &zd);
    let mut angular = p.rear_inertia * zd[TH2] + p.front_inertia * zd[TH3];
    for (point, mass) in [
        (BodyPoint::RearHip, p.rear_mass),
        (BodyPoint::FrontHip, p.front_mass),
    ] {
        let m = model.point(point, &z, &zd);
        let r = [m.position[0] - com[0], m.position[1] - com[1]];
        let w = [m.velocity[0] - v[0], m.velocity[1] - v[1]];
        angular += mass * (r[0] * w[1] - r[1] * w[0]);
    }
    (p.total_mass() * v[0], angular)
}

#[test]
fn momentum_is_conserved_in_flight() {
    // The spine spring and damper are internal: forward momentum and the
    // angular momentum about the COM stay; the legs, massless, add nothing.
    let model = Model::new(Params::PAPER);
    let x = [0.0, 2.0, 0.3, -0.4, 1.7, 0.5, 3.0, -2.0];
    let mut sim = Simulator::at_apex(
        model,
        PitchServo::PAPER,
        NOMINAL,
        Terrain::flat(),
        tight(),
        x,
    );
    let (p0, l0) = com_momenta(&model, &x);
    let (mut worst_p, mut worst_l): (f64, f64) = (0.0, 0.0);
    run(&mut sim, 0.3, |s| {
        let (p, l) = com_momenta(&model, &s.state.x);
        worst_p = worst_p.max((p - p0).abs());
        worst_l = worst_l.max((l - l0).abs());
    })
    .expect("flight");
    assert!(sim.anchors().iter().all(Option::is_none), "left flight");
    assert!(
        sim.state.dissipated_energy > 0.0,
        "the spine damper did nothing"
    );
    assert!(worst_p < 1e-9, "momentum drift {worst_p:e}");
    assert!(worst_l < 1e-9, "angular momentum drift {worst_l:e} of {l0}");
}

fn random_state(seed: u64) -> State {
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let z = [
        0.1 * next(),
        0.22 + 0.05 * next(),
        0.4 * next(),
        0.4 * next(),
    ];
    let zd: Coordinates = core::array::from_fn(|_| 4.0 * next());
    join(&z, &zd)
}

#[test]
fn the_hip_torque_changes_no_angular_momentum_about_the_rear_toe() {
    // In rear stance the ground's force, axial and across the leg, acts at
    // the toe: about the toe only gravity turns the robot, whatever the
    // motor does (its reaction on the body is balanced through the leg).
    let model = Model::new(Params::PAPER);
    let p = &model.params;
    for seed in 1..20 {
        let x = random_state(seed);
        let (z, zd) = split(&x);
        let toe = [z[X1] + 0.08, 0.0];
        let anchors: Anchors = [Some(toe), None];
        let torque = 50.0 * (seed as f64 - 10.0);
        let a = model
            .dynamics(&x, &anchors, torque)
            .expect("regular")
            .acceleration;
        let mut rate = p.rear_inertia * a[TH2] + p.front_inertia * a[TH3];
        let mut gravity = 0.0;
        for (point, mass) in [
            (BodyPoint::RearHip, p.rear_mass),
            (BodyPoint::FrontHip, p.front_mass),
        ] {
            let m = model.point(point, &z, &zd);
            let acc: [f64; 2] = core::array::from_fn(|r| {
                m.bias[r] + (0..DOF).map(|k| m.jacobian[r][k] * a[k]).sum::<f64>()
            });
            let r = [m.position[0] - toe[0], m.position[1] - toe[1]];
            rate += mass * (r[0] * acc[1] - r[1] * acc[0]);
            gravity -= mass * p.gravity * r[0];
        }
        assert!(
            (rate - gravity).abs() < 1e-9 * gravity.abs().max(1.0),
            "seed {seed}: dH/dt {rate} vs gravity moment {gravity}"
        );
    }
}

/// `Q` by Lagrange's equations from finite differences of T, V and the
/// Rayleigh function R: `d/dt dT/dqd - dT/dq + dV/dq + dR/dqd = Q_motor`.
#[test]
fn equations_of_motion_agree_with_a_finite_difference_lagrangian() {
    let model = Model::new(Params::PAPER);
    let p = model.params;
    let unit = |i: usize, s: f64| -> Coordinates {
        core::array::from_fn(|k| if k == i { s } else { 0.0 })
    };
    let add =
        |a: &Coordinates, b: &Coordinates| -> Coordinates { core::array::from_fn(|k| a[k] + b[k]) };
    for (seed, rear, front, torque) in [
        (3, false, false, 0.0),
        (4, true, false, 37.0),
        (5, false, true, 0.0),
        (6, true, true, -21.0),
    ] {
        let (z, zd) = split(&random_state(seed));
        let anchors: Anchors = [
            rear.then_some([z[X1] + 0.05, 0.0]),
            front.then_some([z[X1] + 0.45, 0.0]),
        ];
        let m = model.mass_matrix(&z);
        let forces = model.forces(&z, &zd, &anchors, torque);
        let t = |z: &Coordinates, zd: &Coordinates| model.kinetic_energy(z, zd);
        let v = |z: &Coordinates| model.potential_energy(z, &anchors);
        // Rayleigh: leg dampers on l', the spine damper on the bend rate.
        let rayleigh = |z: &Coordinates, zd: &Coordinates| {
            let mut r = 0.5 * p.spine_damping * (zd[TH3] - zd[TH2]).powi(2);
            for leg in Leg::BOTH {
                if let Some(toe) = anchors[leg.index()] {
                    let hip = model.point(BodyPoint::hip(leg), z, zd);
                    let d = [hip.position[0] - toe[0], hip.position[1] - toe[1]];
                    let rate = (d[0] * hip.velocity[0] + d[1] * hip.velocity[1]) / d[0].hypot(d[1]);
                    r += 0.5 * p.leg_damping * rate * rate;
                }
            }
            r
        };
        // The motor's work tau (phi - th2), phi the rear leg angle (hip to toe).
        let motor = |z: &Coordinates| {
            anchors[0].map_or(0.0, |toe| {
                let phi = (toe[1] - z[Y1]).atan2(toe[0] - z[X1]);
                torque * (phi - z[TH2])
            })
        };
        let d = 1e-3;
        for i in 0..DOF {
            for j in 0..DOF {
                let f = |si: f64, sj: f64| t(&z, &add(&add(&zd, &unit(i, si)), &unit(j, sj)));
                let fd = (f(d, d) - f(d, -d) - f(-d, d) + f(-d, -d)) / (4.0 * d * d);
                assert!(
                    (fd - m[i][j]).abs() < 1e-8,
                    "M[{i}][{j}] {} vs {fd}",
                    m[i][j]
                );
            }
        }
        let momentum = |z: &Coordinates| -> Coordinates {
            core::array::from_fn(|i| {
                (t(z, &add(&zd, &unit(i, d))) - t(z, &add(&zd, &unit(i, -d)))) / (2.0 * d)
            })
        };
        let e = 1e-6;
        let along = |s: f64| -> Coordinates { core::array::from_fn(|k| z[k] + s * zd[k]) };
        let (pp, pm) = (momentum(&along(e)), momentum(&along(-e)));
        for i in 0..DOF {
            let mdot_zd = (pp[i] - pm[i]) / (2.0 * e);
            let diff = |f: &dyn Fn(&Coordinates) -> f64| {
                (f(&add(&z, &unit(i, e))) - f(&add(&z, &unit(i, -e)))) / (2.0 * e)
            };
            let dt_dz = diff(&|q| t(q, &zd));
            let dv_dz = diff(&v);
            let dmotor = diff(&motor);
            let dr_dzd = (rayleigh(&z, &add(&zd, &unit(i, e)))
                - rayleigh(&z, &add(&zd, &unit(i, -e))))
                / (2.0 * e);
            let expected = dt_dz - dv_dz - dr_dzd + dmotor - mdot_zd;
            let scale = expected.abs().max(1.0);
            assert!(
                (forces.generalized[i] - expected).abs() < 1e-5 * scale,
                "case {seed}: Q[{i}] {} vs Lagrangian {expected}",
                forces.generalized[i]
            );
        }
    }
}

#[test]
fn our_coordinates_are_the_papers_in_rear_stance() {
    // q = [th1, th2, th3, l] (eq. 3): the paper's kinetic energy written in
    // its own coordinates equals ours under the change of coordinates.
    let model = Model::new(Params::PAPER);
    let p = model.params;
    for seed in 7..12 {
        let x = random_state(seed);
        let (z, zd) = split(&x);
        let toe = [z[X1] + 0.1, 0.0];
        let q = paper_coordinates(&z, toe);
        let back = from_paper_coordinates(&q, toe);
        assert!((0..DOF).all(|k| (back[k] - z[k]).abs() < 1e-12));
        let [th1, th2, th3, l, th1d, th2d, th3d, ld] = paper_state(&x, toe);
        assert_eq!([th1, th2, th3, l], q);
        // Rear hip P1 = toe - l e(th1): |P1'|^2 = l'^2 + l^2 th1'^2.
        let (s1, c1) = th1.sin_cos();
        let p1d = [-ld * c1 + l * s1 * th1d, -ld * s1 - l * c1 * th1d];
        let p2d = [
            p1d[0] - p.rear_segment * th2.sin() * th2d - p.front_segment * th3.sin() * th3d,
            p1d[1] + p.rear_segment * th2.cos() * th2d + p.front_segment * th3.cos() * th3d,
        ];
        let t_paper = 0.5 * p.rear_mass * (ld * ld + l * l * th1d * th1d)
            + 0.5 * p.rear_inertia * th2d * th2d
            + 0.5 * p.front_mass * (p2d[0] * p2d[0] + p2d[1] * p2d[1])
            + 0.5 * p.front_inertia * th3d * th3d;
        let t_ours = model.kinetic_energy(&z, &zd);
        assert!(
            (t_paper - t_ours).abs() < 1e-12 * t_ours,
            "{t_paper} vs {t_ours}"
        );
        assert!((p1d[0] - zd[X1]).abs() < 1e-12 && (p1d[1] - zd[Y1]).abs() < 1e-12);
    }
}

#[test]
fn the_servo_tracks_its_reference_and_the_printed_sign_does_not() {
    // Ours restores and damps: in each rear stance the body angle follows the
    // reference. The paper's printed law (Kd with the other sign) is
    // anti-damped: the same bound falls or loses track.
    let map = StepMap::paper();
    let tracking = |servo: PitchServo| -> Result<f64, Failure> {
        let mut sim = nominal_sim(servo, map.config);
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let t = sim.state.time + 1e-3;
            while sim.advance(t)? != Advance::Reached {}
            if let Some((t0, th0)) = sim.state.servo_clock {
                if sim.state.time - t0 > 0.01 {
                    let (z, _) = split(&sim.state.x);
                    let reference = NOMINAL.reference(sim.state.time - t0, th0);
                    worst = worst.max((reference - z[TH2]).abs());
                }
            }
        }
        Ok(worst)
    };
    let ours = tracking(PitchServo::PAPER).expect("the nominal bound");
    assert!(
        ours < 2f64.to_radians(),
        "tracking error {} deg",
        ours.to_degrees()
    );
    let printed = tracking(PitchServo {
        kd: -PitchServo::PAPER.kd,
        ..PitchServo::PAPER
    });
    assert!(
        printed.map_or(true, |e| e > 10f64.to_radians()),
        "the printed sign tracked: {printed:?}"
    );
}

#[test]
fn legs_land_at_their_touchdown_angles_on_the_ground() {
    let map = StepMap::paper();
    let mut sim = nominal_sim(map.servo, map.config);
    let mut landed = 0;
    for _ in 0..400 {
        let before = sim.anchors();
        let t = sim.state.time + 1e-3;
        if sim.advance(t).expect("bounds") == Advance::ContactChange {
            let (z, _) = split(&sim.state.x);
            for leg in Leg::BOTH {
                let i = leg.index();
                if let (None, Some(toe)) = (before[i], sim.anchors()[i]) {
                    let hip = map.model.position(BodyPoint::hip(leg), &z);
                    let angle = (toe[1] - hip[1]).atan2(toe[0] - hip[0]);
                    assert!((angle - NOMINAL.touchdown_angle(i)).abs() < 1e-12);
                    assert!(toe[1].abs() < 1e-9, "toe at y = {}", toe[1]);
                    landed += 1;
                }
            }
        }
    }
    assert!(landed >= 4, "{landed} touchdowns");
}

#[test]
fn a_fall_is_a_value_not_a_panic() {
    let map = StepMap::paper();
    // Dropped nose-first with no speed and the servo off: the robot folds.
    let mut sim = Simulator::at_apex(
        map.model,
        OFF,
        NOMINAL,
        Terrain::flat(),
        map.config,
        [0.0, 0.3, -0.5, -0.5, 0.0, 0.0, 0.0, 0.0],
    );
    let fell = sim.step(NOMINAL);
    assert!(
        matches!(
            fell,
            Err(Failure::BodyOnGround { .. }
                | Failure::PitchLimit { .. }
                | Failure::SpineLimit { .. })
        ),
        "{fell:?}"
    );
}
