//! The board's operator panel in the closed loop: the emergency stop puts
//! the firmware in the safe state within one tick and releases it, and the
//! status LED shows each state's pattern.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::panel::Indication;
use canid_firmware::FirmwareConfig;
use canid_host_sim::closed_loop::TickSample;
use canid_host_sim::link::InProcess;
use canid_host_sim::panel::host_panel;
use canid_host_sim::{cycles, ClosedLoop};
use canid_plant::{Model, SimConfig, Terrain};
use canid_shared::protocol::SAFE_STATE_PHASE;
use canid_shared::{ControllerId, ModelParams};

/// The stop is pressed at 1.0005 s (half a period after a tick) for 40 ms.
const PRESS_US: u64 = 1_000_500;
const HOLD_US: u64 = 40_000;

/// A u1 bound of `steps` steps with the stop pressed during `windows`; the
/// ticks and the panel's LED levels.
fn run(windows: Vec<(u64, u64)>, steps: usize) -> (Vec<TickSample>, Vec<(u64, bool)>) {
    let start = cycles::committed_u1().expect("committed limit cycle");
    let firmware = canid_firmware_host::started_firmware(
        &FirmwareConfig::default(),
        ControllerId::PRIMARY,
        None,
    );
    let link = InProcess::new(firmware).with_panel(host_panel(windows));
    let mut cl = ClosedLoop::with_link(
        Model::new(ModelParams::CANID),
        Terrain::flat(),
        SimConfig::default(),
        &start,
        Box::new(link),
    )
    .with_trajectory();
    for _ in 0..steps {
        if cl.run_step().is_err() {
            break;
        }
    }
    let led = cl.panel().expect("the panel").led.pin().levels.clone();
    (cl.trajectory.take().unwrap_or_default(), led)
}

fn is_safe(t: &TickSample) -> bool {
    let c = &t.command;
    t.phase == SAFE_STATE_PHASE
        && c.rear_hip_torque == 0.0
        && c.front_hip_torque == 0.0
        && c.spine_torque == 0.0
}

#[test]
fn the_emergency_stop_gives_the_safe_state_within_one_tick_and_releases_it() {
    let (ticks, led) = run(vec![(PRESS_US, HOLD_US)], 8);
    let us = |t: &TickSample| (t.time * 1e6).round() as u64;
    let pressed = |t: &TickSample| us(t) >= PRESS_US && us(t) < PRESS_US + HOLD_US;
    assert!(ticks.iter().filter(|t| pressed(t)).count() >= 39);
    // Before the press the firmware controls.
    assert!(ticks
        .iter()
        .filter(|t| us(t) < PRESS_US)
        .all(|t| !is_safe(t)));
    // The first tick after the press (at most one period later) and every
    // tick while it is held command zero torque in the safe state.
    let first = ticks
        .iter()
        .find(|t| us(t) >= PRESS_US)
        .expect("a tick after the press");
    assert!(us(first) - PRESS_US <= 1000, "first tick {} us", us(first));
    for t in ticks.iter().filter(|t| pressed(t)) {
        assert!(is_safe(t), "not safe at {} s: {:?}", t.time, t.command);
    }
    // Released, the next tick controls again, and the robot is still
    // bounding 8 steps in.
    let after = ticks
        .iter()
        .find(|t| us(t) >= PRESS_US + HOLD_US)
        .expect("a tick after the release");
    assert!(!is_safe(after), "still safe at {} s", after.time);
    assert!(
        ticks.last().expect("ticks").time > 1.9,
        "the run ended early"
    );
    // The LED: a heartbeat before, steady while pressed, a heartbeat after.
    let lit_at = |t_us: u64| {
        led.iter()
            .take_while(|(when, _)| *when <= t_us)
            .last()
            .is_some_and(|(_, lit)| *lit)
    };
    assert!(lit_at(50_000) && !lit_at(500_000), "no heartbeat: {led:?}");
    for t in (PRESS_US..PRESS_US + HOLD_US).step_by(1000).skip(1) {
        assert!(lit_at(t), "not lit at {t} us while pressed: {led:?}");
    }
    let heartbeat_after = PRESS_US + HOLD_US + 500_000;
    assert_eq!(
        lit_at(heartbeat_after),
        Indication::Running.lit_at(heartbeat_after)
    );
}

#[test]
fn without_a_press_the_panel_changes_nothing() {
    let (with_panel, led) = run(Vec::new(), 4);
    let plain = {
        let mut cl = canid_tests::u1_closed_loop()
            .expect("closed loop")
            .with_trajectory();
        for _ in 0..4 {
            cl.run_step().expect("bounds");
        }
        cl.trajectory.take().unwrap_or_default()
    };
    assert_eq!(with_panel.len(), plain.len());
    for (a, b) in with_panel.iter().zip(&plain) {
        assert_eq!((a.time, a.x, a.command), (b.time, b.x, b.command));
    }
    // A heartbeat: on at 0, off at 0.1 s, on at 1 s, ...
    assert_eq!(led[..2], [(0, true), (100_000, false)]);
}
