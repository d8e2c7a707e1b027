//! The firmware and simulator in closed loop, in-process.

use canid_firmware::{Firmware, FirmwareConfig, RobotLink};
use canid_host_sim::output::trajectory_csv;
use canid_shared::{CommandFrame, ControllerId, SensorFrame};
use canid_tests::u1_closed_loop;

#[test]
fn u1_bounds_on_its_limit_cycle_for_twenty_steps() {
    let mut cl = u1_closed_loop().expect("committed limit cycle");
    let start = cl.sim.state.x;
    let mut last = None;
    for _ in 0..20 {
        last = Some(cl.run_step().expect("u1 keeps bounding"));
    }
    let end = last.expect("steps").end;
    // Back on the section near the start (x1 aside): the committed fixed
    // point (found with the reference integrator) is a fixed point of the
    // fast closed loop too: each component within 0.5% (relative) or
    // within 10 quanta of the fixed-point CAN signals, whichever is wider
    // (the rear leg is mid-swing at the apex, so its rate is the most
    // sensitive: it comes back within 7 quanta of 12 mrad/s).
    let (q, qd) = (
        canid_plant::ApexState::from_state(&start),
        canid_plant::ApexState::from_state(&end),
    );
    let quanta = [
        8e-4, 4e-4, 4e-4, 8e-4, 1e-4, 1e-4, 2e-5, 1.2e-2, 4e-3, 4e-3, 1.2e-2, 2e-3, 2e-3, 2e-4,
        1e-4,
    ];
    let (a, b) = (q.to_vector(), qd.to_vector());
    for i in 0..15 {
        let apart = (a[i] - b[i]).abs() / quanta[i];
        assert!(
            apart <= 10.0 || (a[i] - b[i]).abs() < 5e-3 * a[i].abs().max(1.0),
            "{}: {} vs {} ({apart:.1} quanta)",
            canid_plant::ApexState::NAMES[i],
            b[i],
            a[i]
        );
    }
}

#[test]
fn the_same_run_gives_the_same_bytes() {
    let run = || {
        let mut cl = u1_closed_loop().expect("limit cycle").with_trajectory();
        for _ in 0..3 {
            cl.run_step().expect("bounds");
        }
        trajectory_csv(&cl.trajectory.take().expect("logged"))
    };
    assert_eq!(run(), run());
}

#[test]
fn a_planned_maneuver_runs_in_its_step_only() {
    let mut cl = u1_closed_loop().expect("limit cycle");
    let maneuver = ControllerId::from_name("f+2").expect("name");
    cl.firmware()
        .expect("in-process")
        .schedule_mut()
        .push(maneuver)
        .expect("room");
    let steps: Vec<_> = (0..3).map(|_| cl.run_step().expect("bounds")).collect();
    let names: Vec<_> = steps.iter().map(|s| s.controller.name()).collect();
    assert_eq!(names, ["u1", "f+2", "u1"]);
}

/// A link that corrupts the sensor sample on chosen ticks.
struct FaultyLink {
    sample: SensorFrame,
    tick: u32,
    command: Option<CommandFrame>,
}

impl RobotLink for FaultyLink {
    fn receive_sensors(&mut self) -> Option<SensorFrame> {
        self.tick += 1;
        match self.tick % 3 {
            0 => None,
            1 => {
                let mut s = self.sample;
                s.hip_velocity_y = f32::INFINITY;
                Some(s)
            }
            _ => Some(self.sample),
        }
    }

    fn send_command(&mut self, command: &CommandFrame) {
        self.command = Some(*command);
    }
}

#[test]
fn missing_and_non_finite_samples_give_the_safe_command_and_are_counted() {
    let cl = u1_closed_loop().expect("limit cycle");
    let sample = canid_plant::sensing::sense(&cl.sim);
    let mut fw = Firmware::new(&FirmwareConfig::default());
    let mut link = FaultyLink {
        sample,
        tick: 0,
        command: None,
    };
    let zero = |c: CommandFrame| {
        c.rear_hip_torque == 0.0 && c.front_hip_torque == 0.0 && c.spine_torque == 0.0
    };
    for k in 1..=30u32 {
        fw.service(&mut link);
        let c = link.command.take().expect("a command every tick");
        assert!(c.is_finite());
        assert_eq!(zero(c), k % 3 != 2, "tick {k}: {c:?}");
    }
    let st = fw.status();
    assert_eq!(
        (st.rejected_samples, st.missing_samples, st.ticks),
        (10, 10, 30)
    );
}
