//! The run's streamed files: the writer thread writes the bytes inline
//! formatting gives, in order, and a failed write reaches the caller.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use canid_firmware::FirmwareConfig;
use canid_host_sim::closed_loop::{ClosedLoop, LoggedFrame, TickSample};
use canid_host_sim::cycles;
use canid_host_sim::output::{candump_lines, csv_rows, CSV_HEADER};
use canid_host_sim::run_files::RunFiles;
use canid_plant::{Model, SimConfig, Terrain};
use canid_shared::{ControllerId, ModelParams};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("canid-run-files-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Three steps of a u1 bound, each step's ticks and frames.
fn steps() -> Vec<(Vec<TickSample>, Vec<LoggedFrame>)> {
    let start = cycles::committed_u1().expect("committed limit cycle");
    let mut cl = ClosedLoop::new(
        Model::new(ModelParams::CANID),
        Terrain::flat(),
        SimConfig::default(),
        &FirmwareConfig::default(),
        &start,
        ControllerId::PRIMARY,
    )
    .with_trajectory()
    .with_bus_log();
    (0..3)
        .map(|_| {
            cl.run_step().expect("u1 bounds");
            let ticks = cl.trajectory.as_mut().map(std::mem::take).expect("logged");
            let frames = cl.bus_log.as_mut().map(std::mem::take).expect("logged");
            (ticks, frames)
        })
        .collect()
}

#[test]
fn the_writer_thread_writes_what_inline_formatting_gives() {
    let steps = steps();
    let (mut csv, mut log) = (format!("{CSV_HEADER}\n"), String::new());
    for (ticks, frames) in &steps {
        csv_rows(&mut csv, ticks);
        candump_lines(&mut log, frames, "loopback");
    }
    let dir = scratch("bytes");
    let mut files = RunFiles::create(&dir, "loopback").expect("creates");
    for (ticks, frames) in steps {
        files.append(ticks, frames).expect("hands over");
    }
    let (csv_path, log_path) = files.finish_streams().expect("writes");
    assert_eq!(std::fs::read_to_string(csv_path).expect("csv"), csv);
    assert_eq!(std::fs::read_to_string(log_path).expect("log"), log);
    // Once finished, no more hand-overs.
    assert!(files.append(Vec::new(), Vec::new()).is_err());
}

#[test]
fn a_failed_write_reaches_the_caller() {
    // trajectory.csv is /dev/full: every write fails (ENOSPC) once the
    // buffer is flushed.
    let dir = scratch("full");
    std::fs::create_dir_all(&dir).expect("dir");
    std::os::unix::fs::symlink("/dev/full", dir.join("trajectory.csv")).expect("symlink");
    let mut files = RunFiles::create(&dir, "loopback").expect("creates");
    let steps = steps();
    let mut error = None;
    for _ in 0..100 {
        let Some(e) = steps
            .iter()
            .find_map(|(t, f)| files.append(t.clone(), f.clone()).err())
        else {
            continue;
        };
        error = Some(e);
        break;
    }
    let error = error.or_else(|| files.finish_streams().err());
    let message = error.expect("a write to /dev/full fails").to_string();
    assert!(
        message.contains("trajectory.csv") && message.contains("cannot write"),
        "{message}"
    );
}
