//! Replayed frames, in-process and deterministic (issue 10): after every
//! live frame of one message (or of every message), the frame of the same
//! message sent 1..=15 frames earlier is sent again, with its valid CRC and
//! its old counter, in either direction, from 0, 100, 150 or 1000 ms, for
//! 1 to 200 ms. A 15-frames-old frame carries a counter one ahead of the
//! live one. Replay must never cause a fall: either the trajectory is the
//! clean run's, bit for bit, or the safe state is entered and left and the
//! robot bounds on. The firmware runs on the simulated clock with its
//! real-time watchdog timer, as in `faults.rs`.
#![allow(clippy::expect_used, clippy::panic, clippy::unwrap_used)]

use canid_host_sim::closed_loop::TickSample;
use canid_host_sim::faults::{Direction, Fault};
use canid_host_sim::ClosedLoop;
use canid_tests::{faulty_two_gap_closed_loop, faulty_u1_closed_loop};

/// The closed loop with `fault` (or a fault that never acts): on flat
/// ground, or over two gaps with the firmware planning across them.
fn closed_loop(fault: &str, direction: Direction, gaps: bool) -> ClosedLoop {
    let fault = Fault::parse(fault, direction).unwrap();
    let cl = if gaps {
        faulty_two_gap_closed_loop(fault)
    } else {
        faulty_u1_closed_loop(fault)
    };
    cl.unwrap().with_trajectory()
}

/// Runs whole steps until the simulated time passes `until_s` (or the
/// robot falls): the logged ticks up to `until_s`, and whether it fell.
fn run_until(cl: &mut ClosedLoop, until_s: f64) -> (Vec<TickSample>, bool) {
    let mut fell = false;
    while cl.sim.state.time <= until_s {
        if cl.run_step().is_err() {
            fell = true;
            break;
        }
    }
    let ticks = cl
        .trajectory
        .as_ref()
        .unwrap()
        .iter()
        .filter(|t| t.time <= until_s)
        .copied()
        .collect();
    (ticks, fell)
}

const STARTS_MS: [u64; 4] = [0, 100, 150, 1000];
const DURATIONS_MS: [u64; 4] = [1, 20, 100, 200];
/// After the window, the trajectory is compared for this long more.
const MARGIN_S: f64 = 0.05;

struct Matrix {
    runs: u32,
    unchanged: u32,
    safe_and_back: u32,
}

/// Every age, start and duration for `message` (None: every message), on
/// flat ground.
fn matrix(message: Option<&str>, direction: Direction) -> Matrix {
    matrix_over(message, direction, false)
}

/// The same, on flat ground or (`gaps`) over two gaps.
fn matrix_over(message: Option<&str>, direction: Direction, gaps: bool) -> Matrix {
    let mut m = Matrix {
        runs: 0,
        unchanged: 0,
        safe_and_back: 0,
    };
    let horizon = (STARTS_MS[3] + DURATIONS_MS[3]) as f64 / 1e3 + MARGIN_S;
    let (clean, fell) = run_until(&mut closed_loop("silence@0+0", direction, gaps), horizon);
    assert!(!fell);
    for age in 1..=15 {
        for start in STARTS_MS {
            for duration in DURATIONS_MS {
                let fault = match message {
                    Some(name) => format!("replay={age}:{name}@{start}+{duration}"),
                    None => format!("replay={age}@{start}+{duration}"),
                };
                let until = (start + duration) as f64 / 1e3 + MARGIN_S;
                let mut cl = closed_loop(&fault, direction, gaps);
                let (ticks, fell) = run_until(&mut cl, until);
                assert!(!fell, "{fault} {direction:?}: the robot fell");
                m.runs += 1;
                let reference: Vec<_> = clean.iter().filter(|t| t.time <= until).collect();
                if ticks.len() == reference.len()
                    && ticks.iter().zip(&reference).all(|(a, b)| a == *b)
                {
                    m.unchanged += 1;
                    continue;
                }
                // Changed: only through the safe state, entered and left,
                // and the robot bounds on for 8 more steps.
                let safe: Vec<_> = ticks.iter().filter(|t| t.phase == 3).collect();
                assert!(
                    !safe.is_empty(),
                    "{fault} {direction:?}: the trajectory changed without the safe state"
                );
                let last = cl.trajectory.as_ref().unwrap().last().unwrap();
                assert!(
                    last.phase != 3,
                    "{fault} {direction:?}: still safe at {}",
                    last.time
                );
                for _ in 0..8 {
                    assert!(
                        cl.run_step().is_ok(),
                        "{fault} {direction:?}: fell after the safe state"
                    );
                }
                m.safe_and_back += 1;
            }
        }
    }
    eprintln!(
        "replay {} {direction:?}: {} runs, {} unchanged, {} through the safe state and back",
        message.unwrap_or("every message"),
        m.runs,
        m.unchanged,
        m.safe_and_back
    );
    m
}

#[test]
fn replayed_sensor_frames_never_change_the_run_imu_and_every_message() {
    for message in [None, Some("Imu")] {
        matrix(message, Direction::ToFirmware);
    }
}

#[test]
fn replayed_sensor_frames_never_change_the_run_encoders() {
    for message in ["RearHipEncoder", "FrontHipEncoder"] {
        matrix(Some(message), Direction::ToFirmware);
    }
}

#[test]
fn replayed_sensor_frames_never_change_the_run_legs_estimate_terrain() {
    for message in ["LegSensors", "StateEstimate"] {
        matrix(Some(message), Direction::ToFirmware);
    }
    // On flat ground every terrain frame says "no gap": over two gaps a
    // replayed one (an old distance, or a gap already passed) would move
    // the plan.
    for message in ["TerrainAhead", "TerrainBeyond"] {
        matrix_over(Some(message), Direction::ToFirmware, true);
    }
}

#[test]
fn replayed_commands_never_change_the_run() {
    for message in [None, Some("MotorCommand"), Some("LegTargets")] {
        matrix(message, Direction::ToDrivers);
    }
}
