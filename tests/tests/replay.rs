//! Replayed frames, in-process and deterministic (issue 10): after every
//! live frame of one message (or of every message), the frame of the same
//! message sent 1..=15 frames earlier is sent again, with its valid CRC and
//! its old counter, in either direction, from 0, 100, 150 or 1000 ms, for
//! 1 to 200 ms. A 15-frames-old frame carries a counter one ahead of the
//! live one. Every replayed frame is refused (each run's receiver refuses
//! exactly the frames the fault added, and the runs that can replay do) and
//! every run's trajectory is the clean run's, bit for bit (README, "Refused
//! frames, caught"). The firmware runs on the simulated clock with its
//! real-time watchdog timer, as in `faults.rs`.
#![allow(clippy::expect_used, clippy::panic, clippy::unwrap_used)]

use canid_host_sim::closed_loop::TickSample;
use canid_host_sim::faults::{Direction, Fault};
use canid_host_sim::ClosedLoop;
use canid_shared::protocol::{LinkStats, MESSAGES};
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
    /// Frames the fault added, over all runs.
    injected: u32,
    /// Runs in which the fault added a frame.
    runs_injected: u32,
}

/// The frames `cl`'s fault added, from its link's report ("..., N added").
fn injected(cl: &ClosedLoop) -> u32 {
    let report = cl.link_report().expect("a faulty link reports");
    let (before, _) = report.rsplit_once(" added").expect("an added count");
    let (_, n) = before.rsplit_once(", ").expect("an added count");
    n.parse().expect("a number")
}

/// What the receiver of `direction` refused in `cl`.
fn refused(cl: &mut ClosedLoop, direction: Direction) -> LinkStats {
    match direction {
        Direction::ToFirmware => cl.firmware_node().unwrap().link_stats(),
        Direction::ToDrivers => cl.drivers.link_stats(),
    }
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
        injected: 0,
        runs_injected: 0,
    };
    // The replayed message's period (every message: the 1 kHz ones'), ms.
    let period_ms = message.map_or(1, |name| {
        let spec = MESSAGES.iter().find(|s| s.name == name).unwrap();
        u64::from(spec.transmission.period_us()) / 1000
    });
    let horizon = (STARTS_MS[3] + DURATIONS_MS[3]) as f64 / 1e3 + MARGIN_S;
    let mut clean_loop = closed_loop("silence@0+0", direction, gaps);
    let (clean, fell) = run_until(&mut clean_loop, horizon);
    assert!(!fell);
    assert_eq!(
        refused(&mut clean_loop, direction).rejected(),
        0,
        "the clean run"
    );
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
                // Every frame the fault added was refused, and only those;
                // none as a duplicate (an older frame has another counter).
                let (added, stats) = (injected(&cl), refused(&mut cl, direction));
                assert!(
                    stats.rejected() == added && stats.repeated == 0,
                    "{fault} {direction:?}: {added} frames replayed, refused {stats:?}"
                );
                // 200 ms from 1 s hold frames of every period (<= 100 ms),
                // each with one `age` periods older before it.
                if start == 1000 && duration == 200 && age * period_ms <= 900 {
                    assert!(added > 0, "{fault} {direction:?}: nothing replayed");
                }
                m.injected += added;
                m.runs_injected += u32::from(added > 0);
                let reference: Vec<_> = clean.iter().filter(|t| t.time <= until).collect();
                let safe = ticks.iter().any(|t| t.phase == 3);
                assert!(
                    ticks.len() == reference.len()
                        && ticks.iter().zip(&reference).all(|(a, b)| a == *b),
                    "{fault} {direction:?}: the trajectory is not the clean run's ({} the safe state)",
                    if safe { "through" } else { "without" }
                );
                m.unchanged += 1;
            }
        }
    }
    eprintln!(
        "replay {} {direction:?}: {} runs, {} unchanged, {} frames replayed in {} runs, all refused",
        message.unwrap_or("every message"),
        m.runs,
        m.unchanged,
        m.injected,
        m.runs_injected
    );
    assert_eq!((m.runs, m.unchanged), (240, 240));
    assert!(m.runs_injected > 0 && m.injected > 0);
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
