//! The DBC file and the Rust codec agree: frames the codec produced (a real
//! closed-loop bus log, with every message, contact events and a gap in
//! view, plus edge values) are decoded by cantools, an independent DBC
//! reader, and every signal's raw value must equal what the codec wrote.
//!
//! Needs Python with cantools: `scripts/test-all` installs it into
//! `target/py`; `CANID_PYTHON` names another interpreter. Without it the
//! test fails with that message (it never skips).
#![allow(clippy::expect_used, clippy::panic, clippy::unwrap_used)]

use canid_host_sim::closed_loop::LoggedFrame;
use canid_host_sim::output::candump_log;
use canid_shared::protocol::messages::{COUNTER_SIGNAL, CRC_SIGNAL};
use canid_shared::protocol::{CanFrame, Imu, LegSensors, Message, MessageKind, StateEstimate};
use canid_shared::TerrainAhead;
use std::path::PathBuf;
use std::process::Command;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("CANID_PYTHON") {
        return p.into();
    }
    let venv = workspace().join("target/py/bin/python");
    if !venv.exists() {
        panic!(
            "no Python with cantools at {}: run `bash scripts/test-all` (it installs it), or `python3 -m venv target/py && target/py/bin/pip install cantools`, or set CANID_PYTHON",
            venv.display()
        );
    }
    venv
}

fn bus_frames() -> Vec<CanFrame> {
    let mut cl = canid_tests::gap_closed_loop(1.2, 0.4)
        .expect("closed loop")
        .with_bus_log();
    for _ in 0..3 {
        cl.run_step().expect("bounds");
    }
    let mut frames: Vec<CanFrame> = cl.bus_log.take().unwrap().iter().map(|l| l.frame).collect();
    // Edge values: saturation both ways and "not available".
    for (i, v) in [1e9f32, -1e9, f32::NAN].into_iter().enumerate() {
        frames.push(
            Message::Imu(Imu {
                rear_angle: v,
                front_angle: -v,
                rear_rate: v,
                front_rate: 0.0,
            })
            .encode(i as u8),
        );
    }
    // Unsigned numbers' "not available" code (all ones).
    frames.push(
        Message::LegSensors(LegSensors {
            rear_length: f32::NAN,
            front_length: 1e9,
            ..LegSensors::default()
        })
        .encode(3),
    );
    frames.push(
        Message::StateEstimate(StateEstimate {
            hip_height: f32::INFINITY,
            ..StateEstimate::default()
        })
        .encode(4),
    );
    frames.push(
        Message::TerrainAhead(Some(TerrainAhead {
            distance_to_near_edge: f32::NAN,
            width: f32::NAN,
            gap_number: 3,
        }))
        .encode(5),
    );
    frames.push(
        Message::TerrainBeyond(Some(TerrainAhead {
            distance_to_near_edge: -1.25,
            width: 0.3,
            gap_number: 4,
        }))
        .encode(6),
    );
    frames
}

#[test]
fn cantools_decodes_every_codec_frame_to_the_codec_values() {
    let frames = bus_frames();
    let kinds: std::collections::BTreeSet<u16> = frames.iter().map(|f| f.standard_id()).collect();
    assert_eq!(kinds.len(), 9, "the log holds every message: {kinds:x?}");
    let dir = std::env::temp_dir().join(format!("canid-dbc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("bus.log");
    let logged: Vec<_> = frames
        .iter()
        .enumerate()
        .map(|(i, f)| LoggedFrame {
            time_us: i as u64,
            frame: *f,
        })
        .collect();
    std::fs::write(&log, candump_log(&logged, "vcan0")).unwrap();
    let out = Command::new(python())
        .arg(workspace().join("scripts/dbc_decode.py"))
        .arg(workspace().join("shared/canid.dbc"))
        .arg(&log)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "cantools failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), frames.len());
    let mut checked = 0;
    for (frame, line) in frames.iter().zip(lines) {
        let decoded: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(decoded["id"], frame.standard_id());
        let spec = MessageKind::from_id(frame.standard_id()).unwrap().spec();
        for signal in [&CRC_SIGNAL, &COUNTER_SIGNAL]
            .into_iter()
            .chain(spec.signals)
        {
            let theirs = decoded["signals"][signal.name]
                .as_f64()
                .unwrap_or_else(|| panic!("{}: no {}", spec.name, signal.name));
            let factor: f64 = format!("{}", signal.factor).parse().unwrap();
            let raw = (theirs / factor).round() as i64;
            assert_eq!(
                raw,
                i64::from(signal.read_raw(frame.bytes())),
                "{} {} in {:02X?}",
                spec.name,
                signal.name,
                frame.bytes()
            );
            // And the physical value, where it is a number.
            let ours = signal.read(frame.bytes());
            if ours.is_finite() {
                assert!((f64::from(ours) - theirs).abs() <= 1e-6 * theirs.abs().max(1.0));
            }
            checked += 1;
        }
    }
    eprintln!("{} frames, {checked} signals agree", frames.len());
    let _ = std::fs::remove_dir_all(dir);
}
