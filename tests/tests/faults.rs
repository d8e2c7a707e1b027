//! Link faults between the nodes, in-process and deterministic: the firmware
//! on the simulated clock with its real-time watchdog timer (as
//! `canid-firmware-host --timing realtime` runs), every frame through the codec.
//! For each fault: nothing panics, the refused frames are counted, the safe
//! state is on the bus within its documented bound (2.5 ms after the last
//! valid frame) and ends when the link is back, and the robot bounds on.
//! The same faults over a real vcan interface are in `vcan.rs`.
#![allow(clippy::expect_used, clippy::panic, clippy::unwrap_used)]

use canid_host_sim::closed_loop::{LoggedFrame, TickSample};
use canid_host_sim::faults::{Direction, Fault};
use canid_shared::protocol::{Message, SAFE_STATE_PHASE};
use canid_tests::faulty_u1_closed_loop;

struct Outcome {
    steps: usize,
    /// Simulated µs of every MotorCommand flagged safe state.
    safe_at: Vec<u64>,
    firmware_refused: u32,
    firmware_safe_entries: u32,
    driver_safe_ticks: u32,
    driver_refused: u32,
    saturated_ticks: u32,
    stale_commands: u32,
    max_safe_latency_us: u32,
    /// Frames the firmware accepted.
    firmware_accepted: u32,
    /// Every logged tick.
    trajectory: Vec<TickSample>,
    /// Every frame on the bus (the sensor frames as sent, before the
    /// fault; the firmware's as it sent them).
    bus_log: Vec<LoggedFrame>,
}

fn run(fault: &str, direction: Direction) -> Outcome {
    let fault = Fault::parse(fault, direction).unwrap();
    let mut cl = faulty_u1_closed_loop(fault)
        .unwrap()
        .with_bus_log()
        .with_trajectory();
    let mut steps = 0;
    for _ in 0..10 {
        if cl.run_step().is_err() {
            break;
        }
        steps += 1;
    }
    let safe_at = cl
        .bus_log
        .as_ref()
        .unwrap()
        .iter()
        .filter_map(|l| match Message::decode(&l.frame) {
            Ok(r) => match r.message {
                Message::MotorCommand(c) if c.phase == SAFE_STATE_PHASE => Some(l.time_us),
                _ => None,
            },
            Err(_) => None,
        })
        .collect();
    let node = cl.firmware_node().unwrap();
    let l = node.link_stats();
    let saturated_ticks = node.firmware.status().saturated_ticks;
    let (stale_commands, max_safe_latency_us) = (
        node.stats().stale_commands,
        node.stats().max_safe_latency_us,
    );
    // Whatever the fault: no command from stale data.
    assert_eq!(stale_commands, 0, "{fault:?}: commands from stale data");
    // The tick schedule: the next tick at most 1.5 ms after the data went
    // stale (on the simulated clock no tick is ever late).
    assert!(node.stats().max_safe_after_stale_us <= 1_500);
    Outcome {
        steps,
        safe_at,
        firmware_refused: l.rejected(),
        firmware_safe_entries: node.firmware.status().safe_entries,
        driver_safe_ticks: cl.drivers.stats.safe_ticks,
        driver_refused: cl.drivers.link_stats().rejected(),
        saturated_ticks,
        stale_commands,
        max_safe_latency_us,
        firmware_accepted: l.accepted,
        trajectory: cl.trajectory.take().unwrap(),
        bus_log: cl.bus_log.take().unwrap(),
    }
}

const START: u64 = 1_000_000;

fn assert_safe_within_bound(o: &Outcome, end_us: u64, what: &str) {
    let first = *o
        .safe_at
        .first()
        .unwrap_or_else(|| panic!("{what}: no safe command"));
    let last = *o.safe_at.last().unwrap();
    eprintln!(
        "{what}: safe state from {:.1} ms after the fault began to {:.1} ms after it ended, {} safe commands, {} us after the last valid frame",
        (first - START) as f64 / 1e3,
        (last as f64 - end_us as f64) / 1e3,
        o.safe_at.len(),
        o.max_safe_latency_us
    );
    // The bound: 1.5 ms of freshness, then the next tick (<= 1 ms), on
    // the bus and on the firmware's own clock.
    assert!(
        (START..=START + 2_500).contains(&first),
        "{what}: first safe command at {first}"
    );
    assert!(
        o.max_safe_latency_us <= 2_500,
        "{what}: {}",
        o.max_safe_latency_us
    );
    assert_eq!(o.stale_commands, 0);
    // Back to control at the first complete, fresh sample.
    assert!(last < end_us + 2_000, "{what}: safe until {last}");
    assert_eq!(o.steps, 10, "{what}: the robot did not bound on");
}

#[test]
fn silence_engages_the_safe_state_within_its_bound_and_control_resumes() {
    for ms in [20, 100] {
        let o = run(&format!("silence@1000+{ms}"), Direction::ToFirmware);
        assert_safe_within_bound(&o, START + ms * 1000, &format!("silence {ms} ms"));
        assert_eq!(o.firmware_safe_entries, 1);
    }
}

#[test]
fn a_lost_message_is_bridged_once_and_then_stale() {
    let o = run("drop:LegSensors@1000+20", Direction::ToFirmware);
    assert_safe_within_bound(&o, START + 20_000, "LegSensors dropped");
    // One lost frame is bridged by the previous one: no safe state.
    let o = run("drop:Imu@1000+1", Direction::ToFirmware);
    assert!(o.safe_at.is_empty(), "one lost Imu frame: {:?}", o.safe_at);
}

#[test]
fn corrupt_and_replayed_frames_are_refused_and_counted() {
    for fault in ["corrupt:Imu@1000+20", "corrupt@1000+20"] {
        let o = run(fault, Direction::ToFirmware);
        assert!(
            o.firmware_refused >= 20,
            "{fault}: {} refused",
            o.firmware_refused
        );
        assert_safe_within_bound(&o, START + 20_000, fault);
    }
    // Old frames sent again among the live ones: refused by their counter,
    // and the live stream carries on.
    let o = run("replay@1000+20", Direction::ToFirmware);
    assert!(
        o.firmware_refused >= 20 * 4,
        "replay: {} refused",
        o.firmware_refused
    );
    assert!(o.safe_at.is_empty(), "replay: safe state");
    assert_eq!(o.steps, 10);
}

#[test]
fn duplicates_and_unknown_ids_are_counted_and_change_nothing() {
    let clean = run("silence@0+0", Direction::ToFirmware);
    for fault in ["duplicate@1000+200", "unknown@1000+200"] {
        let o = run(fault, Direction::ToFirmware);
        // Every frame of the window (about 4.5 per cycle) once more.
        assert!(
            o.firmware_refused >= 200 * 4,
            "{fault}: {} refused",
            o.firmware_refused
        );
        assert!(o.safe_at.is_empty(), "{fault}: safe state");
        assert_eq!(o.steps, 10);
        assert_eq!(clean.safe_at.len(), 0);
        // Nothing changed: the firmware took the same frames and sent the
        // same commands at the same times, and the run is the clean one.
        assert!(
            o.bus_log == clean.bus_log,
            "{fault}: the bus log differs from the clean run's ({} frames against {})",
            o.bus_log.len(),
            clean.bus_log.len()
        );
        assert!(
            o.trajectory == clean.trajectory,
            "{fault}: the trajectory differs from the clean run's"
        );
        assert_eq!(clean.firmware_refused, 0);
        assert_eq!(
            o.firmware_accepted, clean.firmware_accepted,
            "{fault}: frames accepted"
        );
    }
}

#[test]
fn a_zero_delay_changes_nothing() {
    let run = |fault: &str| {
        let fault = Fault::parse(fault, Direction::ToFirmware).unwrap();
        let mut cl = faulty_u1_closed_loop(fault).unwrap().with_trajectory();
        for _ in 0..6 {
            cl.run_step().unwrap();
        }
        cl.trajectory.take().unwrap()
    };
    assert!(run("delay=0@1000+200") == run("silence@0+0"));
}

#[test]
fn late_frames_are_refused_when_they_arrive_out_of_order() {
    let o = run("delay=3@1000+50", Direction::ToFirmware);
    assert!(o.firmware_refused > 0);
    assert_safe_within_bound(&o, START + 50_000, "delay 3 ms");
}

#[test]
fn torque_beyond_the_actuators_is_limited_and_counted() {
    let clean = run("silence@0+0", Direction::ToFirmware);
    assert_eq!(clean.saturated_ticks, 0);
    // Late sensor frames wind the spine law up against its limit.
    let o = run("delay=5@1000+1000", Direction::ToFirmware);
    eprintln!("delay 5 ms for 1 s: {} saturated ticks", o.saturated_ticks);
    assert!(o.saturated_ticks >= 100, "{}", o.saturated_ticks);
}

#[test]
fn the_drivers_zero_the_torque_when_commands_stop_or_are_corrupt() {
    let o = run("silence@1000+20", Direction::ToDrivers);
    // Commands older than 1.5 ms are not applied: from the second silent
    // tick on, for the rest of the window.
    assert!(
        (18..=20).contains(&o.driver_safe_ticks),
        "{}",
        o.driver_safe_ticks
    );
    assert_eq!(o.steps, 10);
    let o = run("corrupt:MotorCommand@1000+20", Direction::ToDrivers);
    assert!(o.driver_refused >= 20 && o.driver_safe_ticks >= 18);
    assert_eq!(o.steps, 10);
}
