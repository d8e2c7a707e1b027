//! The closed loop over a real SocketCAN interface: the firmware and the
//! simulator as two processes (`canid-firmware`, `canid-host-sim bound
//! --can`). Lockstep must be the in-process run byte for byte; real time
//! must bound for over 2 s and report its latency; faults injected between
//! the nodes must be refused, counted, answered by the safe state within its
//! bound, and recovered from.
//!
//! Runs where vcan exists; `scripts/vm-test` runs it inside a QEMU guest on
//! machines without CAN. See `canid_tests::vcan` for the variables.
#![allow(clippy::expect_used, clippy::panic, clippy::unwrap_used)]

use canid_tests::{vcan, Vcan};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;

/// One interface: the tests take turns.
static BUS: Mutex<()> = Mutex::new(());

fn env() -> Option<Vcan> {
    match vcan() {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    }
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("canid-vcan-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The firmware process; killed if a test fails before it exits, so it
/// cannot answer the next test's frames.
struct FirmwareProcess(Option<Child>);

impl Drop for FirmwareProcess {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Real-time runs slowed by `CANID_RT_TIME_SCALE` (default 1: 1 kHz of
/// wall time); scripts/vm-test sets 0.05 because the emulated CPU simulates
/// the robot at ~0.3x real time.
fn time_scale() -> String {
    std::env::var("CANID_RT_TIME_SCALE").unwrap_or_else(|_| "1".into())
}

/// Starts the firmware process and waits until its socket is open.
fn firmware(v: &Vcan, args: &[&str]) -> FirmwareProcess {
    let mut child = Command::new(v.bin_dir.join("canid-firmware"))
        .current_dir(&v.work_dir)
        .args(["--can", &v.interface, "--idle-exit", "2"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("canid-firmware starts");
    let mut line = String::new();
    BufReader::new(child.stderr.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(
        line.starts_with("canid-firmware: on"),
        "firmware said: {line}"
    );
    FirmwareProcess(Some(child))
}

/// The firmware's final counters, `name=value`.
fn firmware_stats(mut process: FirmwareProcess) -> std::collections::HashMap<String, u64> {
    let out = process.0.take().unwrap().wait_with_output().unwrap();
    assert!(out.status.success(), "canid-firmware failed: {:?}", out);
    let text = String::from_utf8(out.stdout).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("canid-firmware:"))
        .unwrap_or_else(|| panic!("no stats line in {text}"));
    eprintln!("{line}");
    line.split_whitespace()
        .skip(1)
        .filter(|kv| !kv.starts_with("stale_by_message"))
        .map(|kv| {
            let (k, v) = kv.split_once('=').unwrap();
            (k.to_string(), v.parse().unwrap())
        })
        .collect()
}

fn simulate(v: &Vcan, out: &Path, args: &[&str]) -> String {
    let result = Command::new(v.bin_dir.join("canid-host-sim"))
        .current_dir(&v.work_dir)
        .arg("bound")
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .expect("canid-host-sim runs");
    let stdout = String::from_utf8_lossy(&result.stdout).into_owned();
    assert!(
        result.status.success(),
        "bound {args:?} failed ({}):\n{stdout}\n{}",
        result.status,
        String::from_utf8_lossy(&result.stderr)
    );
    stdout
}

/// can-utils' candump: `CANID_CANDUMP`, else on the PATH (scripts/vm-test
/// puts it in the guest; `apt-get install can-utils` on a workstation).
fn candump_path() -> PathBuf {
    if let Some(p) = std::env::var_os("CANID_CANDUMP") {
        return p.into();
    }
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join("candump"))
            .find(|p| p.exists())
    });
    found.unwrap_or_else(|| {
        panic!(
            "candump not found: install can-utils (apt-get install can-utils) or set CANID_CANDUMP"
        )
    })
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn lockstep_over_vcan_is_the_in_process_run_byte_for_byte() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let Some(v) = env() else { return };
    let run = ["--steps", "8", "--gap", "1.2:0.4"];
    let fw = firmware(&v, &[]);
    // can-utils' candump records the wire independently of our log (into a
    // file: a pipe nobody reads would fill and make it drop frames).
    let wire_log = out_dir("lockstep-candump").join("candump.log");
    let candump = Command::new(candump_path())
        .args(["-L", &v.interface])
        .stdout(std::fs::File::create(&wire_log).unwrap())
        .spawn()
        .expect("candump starts");
    std::thread::sleep(std::time::Duration::from_millis(300));
    let over_can = out_dir("lockstep-can");
    let can_args: Vec<&str> = run
        .iter()
        .copied()
        .chain(["--can", v.interface.as_str()])
        .collect();
    simulate(&v, &over_can, &can_args);
    let stats = firmware_stats(fw);
    // SIGTERM, not kill(): candump then flushes its output before it exits.
    std::thread::sleep(std::time::Duration::from_millis(300));
    let stopped = Command::new("kill")
        .args(["-TERM", &candump.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(stopped.success());
    candump.wait_with_output().unwrap();
    let wire = std::fs::read(&wire_log).unwrap();
    let in_process = out_dir("lockstep-local");
    simulate(&v, &in_process, &run);
    let a = std::fs::read(in_process.join("trajectory.csv")).unwrap();
    let b = std::fs::read(over_can.join("trajectory.csv")).unwrap();
    eprintln!(
        "trajectory.csv: in-process {} bytes fnv1a {:016x}, over {} {} bytes fnv1a {:016x}",
        a.len(),
        fnv1a(&a),
        v.interface,
        b.len(),
        fnv1a(&b)
    );
    assert!(a == b, "the trajectories differ");
    let log_a = std::fs::read_to_string(in_process.join("bus.log")).unwrap();
    let log_b = std::fs::read_to_string(over_can.join("bus.log")).unwrap();
    assert_eq!(
        log_a.replace(" loopback ", &format!(" {} ", v.interface)),
        log_b,
        "the bus logs differ"
    );
    // What candump saw on vcan is what the run logged, frame for frame
    // (its time stamps are wall clock, ours simulated).
    let frames = |log: &str| -> Vec<String> {
        log.lines()
            .filter_map(|l| l.split_whitespace().nth(2).map(str::to_string))
            .collect()
    };
    let seen = frames(&String::from_utf8_lossy(&wire));
    let logged = frames(&log_b);
    eprintln!(
        "candump saw {} frames, bus.log has {}",
        seen.len(),
        logged.len()
    );
    assert!(seen == logged, "candump and bus.log differ");
    assert_eq!(stats["rejected"], 0);
    // The run stops at the 8th apex; the firmware has seen the 7 before it.
    assert!(stats["apexes"] >= 7, "{stats:?}");
}

/// The `real time:` line's figures.
fn realtime_figures(stdout: &str) -> (u64, u64, u64, u64, u64) {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("real time:"))
        .unwrap_or_else(|| panic!("no real-time report in:\n{stdout}"));
    eprintln!("{line}");
    let numbers: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
        .collect();
    // cycles, p50, p99, max (p50/p99 are followed by their digits "50", "99").
    (numbers[0], numbers[2], numbers[4], numbers[5], numbers[6])
}

/// A real-time run of `steps` steps (firmware without mesh) with the extra
/// `bound` arguments: the simulator's output, the firmware's counters and
/// the output directory.
fn real_time_run(
    v: &Vcan,
    name: &str,
    steps: u32,
    extra: &[&str],
) -> (String, std::collections::HashMap<String, u64>, PathBuf) {
    let scale = time_scale();
    let realtime = ["--timing", "realtime", "--time-scale", scale.as_str()];
    let mut fw_args = vec!["--no-mesh"];
    fw_args.extend(realtime);
    let fw = firmware(v, &fw_args);
    let out = out_dir(name);
    let steps = steps.to_string();
    let mut args = vec!["--steps", steps.as_str(), "--can", v.interface.as_str()];
    args.extend(realtime);
    args.extend(extra);
    let stdout = simulate(v, &out, &args);
    (stdout, firmware_stats(fw), out)
}

#[test]
fn real_time_bounds_for_over_two_seconds_and_reports_latency() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let Some(v) = env() else { return };
    let scale = time_scale();
    let (stdout, stats, _) = real_time_run(&v, "realtime", 10, &[]);
    let (cycles, p50, p99, max, misses) = realtime_figures(&stdout);
    assert!(cycles >= 2000, "{cycles} cycles: under 2 s");
    let deadline_us = (500.0 / scale.parse::<f64>().unwrap()) as u64;
    assert!(
        p50 <= deadline_us && p50 <= p99 && p99 <= max,
        "{p50} {p99} {max}"
    );
    assert!(misses * 10 < cycles, "{misses} deadline misses of {cycles}");
    assert_eq!(stats["rejected"], 0);
}

/// The times (simulated µs) of the MotorCommands flagged as the firmware's
/// safe state in a candump log.
fn safe_commands(log: &str) -> Vec<u64> {
    log.lines()
        .filter_map(|l| {
            let (time, rest) = l.strip_prefix('(')?.split_once(')')?;
            let frame = rest.split_whitespace().nth(1)?;
            let data = frame.strip_prefix("080#")?;
            let byte1 = u8::from_str_radix(&data[2..4], 16).ok()?;
            let byte2 = u8::from_str_radix(&data[4..6], 16).ok()?;
            let phase = (byte1 >> 7) | ((byte2 & 1) << 1);
            let (s, us) = time.split_once('.')?;
            (phase == 3).then(|| {
                s.parse::<u64>().ok().unwrap() * 1_000_000 + us.parse::<u64>().ok().unwrap()
            })
        })
        .collect()
}

#[test]
fn faults_between_the_nodes_are_refused_counted_and_recovered_from() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let Some(v) = env() else { return };
    // (fault, direction, firmware refuses frames, safe state expected,
    // how long after the window the safe state may last, ms)
    let cases = [
        ("silence@500+20", "to-firmware", false, true, 5),
        ("drop:LegSensors@500+20", "to-firmware", false, true, 5),
        ("corrupt:Imu@500+20", "to-firmware", true, true, 5),
        ("replay@500+20", "to-firmware", true, false, 5),
        ("duplicate@500+200", "to-firmware", true, false, 5),
        ("unknown@500+200", "to-firmware", true, false, 5),
        // Delayed frames still arrive for 5 ms after the window, then
        // interleave with live ones (refused) until the counters re-sync.
        ("delay=5@500+20", "to-firmware", false, true, 10),
        ("silence@500+20", "to-drivers", false, false, 5),
    ];
    for (fault, direction, refused, safe, recovery_ms) in cases {
        eprintln!("== {fault} {direction}");
        let (stdout, stats, out) = real_time_run(
            &v,
            "fault",
            6,
            &["--fault", fault, "--fault-direction", direction],
        );
        realtime_figures(&stdout);
        if refused {
            assert!(stats["rejected"] > 0, "{fault}: nothing refused");
        }
        let log = std::fs::read_to_string(out.join("bus.log")).unwrap();
        let all_safe = safe_commands(&log);
        // Real time on an emulated, shared CPU misses a cycle now and then
        // outside the fault too: such stray safe commands are counted and
        // bounded; the fault's own answer is judged in its window.
        let (start, end) = (500_000u64, 520_000u64);
        let stray = all_safe
            .iter()
            .filter(|t| **t < start || **t > end + 15_000)
            .count();
        eprintln!("{fault}: {stray} stray safe commands outside the fault");
        assert!(
            stray <= 5,
            "{fault}: {stray} safe commands outside the fault"
        );
        let episode: Vec<u64> = all_safe
            .into_iter()
            .filter(|t| (start..=end + 15_000).contains(t))
            .collect();
        if safe {
            assert!(stats["safe_entries"] >= 1, "{fault}: no safe state");
            let first = *episode
                .first()
                .unwrap_or_else(|| panic!("{fault}: no safe command on the bus"));
            let last = *episode.last().unwrap();
            eprintln!(
                "{fault}: safe state from {:.1} ms after the fault began to {:.1} ms after it ended (simulated time)",
                (first - start) as f64 / 1e3,
                (last as f64 - end as f64) / 1e3
            );
            // Documented bound: 2.5 ms after the last valid frame; 2 ms more
            // for the scheduling jitter of two processes.
            assert!(first <= start + 4_500, "{fault}: safe state at {first} us");
            assert!(
                last <= end + recovery_ms * 1000,
                "{fault}: still safe at {last} us"
            );
        }
        if direction == "to-drivers" {
            let line = stdout.lines().find(|l| l.starts_with("drivers:")).unwrap();
            eprintln!("{line}");
            assert!(!line.contains(" 0 ticks without a fresh command"), "{line}");
        }
    }
}
