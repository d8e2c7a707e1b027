//! The closed loop over a real SocketCAN interface: the firmware and the
//! simulator as two processes (`canid-firmware-host`, `canid-host-sim bound
//! --can`). Lockstep must be the in-process run byte for byte; real time
//! must bound for over 2 s; faults injected between the nodes must be
//! refused, counted, answered by the safe state within its bound, and
//! recovered from.
//!
//! Real time here runs on a shared (in CI: an emulated) CPU, so its timing
//! follows the machine's load. The real-time tests therefore assert the
//! safety invariants, which hold whatever the timing: no command from stale
//! data (the firmware checks every tick), no torque applied from a command
//! older than 1.5 ms (checked here against bus.log and trajectory.csv), the
//! safe state within its bound of the last valid frame on the firmware's
//! tick schedule (less the time its timer ran late because the process did
//! not get the CPU), control back after the fault, integrity counters at
//! zero. The
//! timing figures (latency, deadline misses, when the safe state began and
//! ended on the simulated clock, safe states outside the fault) are printed,
//! not asserted.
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
/// the robot slower than real time (docs/performance.md).
fn time_scale() -> String {
    std::env::var("CANID_RT_TIME_SCALE").unwrap_or_else(|_| "1".into())
}

/// Starts the firmware process and waits until its socket is open.
fn firmware(v: &Vcan, args: &[&str]) -> FirmwareProcess {
    let mut child = Command::new(v.bin_dir.join("canid-firmware-host"))
        .current_dir(&v.work_dir)
        .args(["--can", &v.interface, "--idle-exit", "2"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("canid-firmware-host starts");
    let mut line = String::new();
    BufReader::new(child.stderr.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(
        line.starts_with("canid-firmware-host: on"),
        "firmware said: {line}"
    );
    FirmwareProcess(Some(child))
}

/// The firmware's final counters, `name=value`.
fn firmware_stats(mut process: FirmwareProcess) -> std::collections::HashMap<String, u64> {
    let out = process.0.take().unwrap().wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "canid-firmware-host failed: {:?}",
        out
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("canid-firmware-host:"))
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
    // What candump saw on vcan is what the run logged: every frame of each
    // node, in that node's order (its time stamps are wall clock, ours
    // simulated). Across the two processes the order candump sees is the
    // kernel's: with two CPUs, a frame the simulator sends in answer to the
    // firmware's can reach candump before the firmware's frame does (each
    // CPU delivers its own writes), so the interleaving is counted, not
    // required.
    let frames = |log: &str| -> Vec<String> {
        log.lines()
            .filter_map(|l| l.split_whitespace().nth(2).map(str::to_string))
            .collect()
    };
    let seen = frames(&String::from_utf8_lossy(&wire));
    let logged = frames(&log_b);
    let from_firmware = |f: &String| f.starts_with("080#") || f.starts_with("090#");
    let by = |v: &[String], firmware: bool| -> Vec<String> {
        v.iter()
            .filter(|f| from_firmware(f) == firmware)
            .cloned()
            .collect()
    };
    let interleaved = seen.iter().zip(&logged).filter(|(a, b)| a != b).count();
    eprintln!(
        "candump saw {} frames, bus.log has {}; {interleaved} places where the two processes' frames interleave otherwise",
        seen.len(),
        logged.len()
    );
    for firmware in [false, true] {
        let (a, b) = (by(&seen, firmware), by(&logged, firmware));
        if let Some(i) = (0..a.len().max(b.len())).find(|&i| a.get(i) != b.get(i)) {
            let around = |v: &[String]| v[i.saturating_sub(3)..(i + 4).min(v.len())].join(" ");
            panic!(
                "candump and bus.log differ in the {} frames at {i}: candump {} / bus.log {}",
                if firmware {
                    "firmware's"
                } else {
                    "simulator's"
                },
                around(&a),
                around(&b)
            );
        }
    }
    assert_eq!(stats["rejected"], 0);
    assert_eq!(stats["stale_commands"], 0);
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

/// The invariants every real-time run keeps, whatever the timing: no
/// command from stale data, no frame that the bus itself could not have
/// produced, and the drivers apply no torque without a command of at most
/// 1.5 ms before.
fn assert_real_time_invariants(what: &str, stats: &Stats, out: &Path, corrupted: bool) {
    assert_eq!(
        stats["stale_commands"], 0,
        "{what}: commands from stale data"
    );
    if !corrupted {
        for k in ["bad_crc", "bad_length", "unknown_id", "foreign"] {
            assert_eq!(stats[k], 0, "{what}: {k}");
        }
    }
    let checked = torque_only_from_fresh_commands(what, out);
    eprintln!(
        "{what}: timing figures (not asserted): {} refused ({} early, {} out of sequence, {} repeated), {} lost, {} safe-state ticks, safe state at most {} us after the last valid frame (firmware clock; on its tick schedule {} us after the data went stale); {checked} ticks with torque checked",
        stats["rejected"],
        stats["early"],
        stats["out_of_sequence"],
        stats["repeated"],
        stats["lost"],
        stats["safe_ticks"],
        stats["max_safe_latency_us"],
        stats["max_safe_after_stale_us"]
    );
}

/// Every tick of trajectory.csv with a torque applied has a MotorCommand
/// with exactly those torques on the bus (bus.log, the same simulated
/// clock) at most 1.5 ms before it: the drivers never apply a stale
/// command. The ticks checked.
fn torque_only_from_fresh_commands(what: &str, out: &Path) -> usize {
    use canid_shared::protocol::{CanFrame, Message};
    let log = std::fs::read_to_string(out.join("bus.log")).unwrap();
    let commands: Vec<(u64, [f32; 3])> = log
        .lines()
        .filter_map(|l| {
            let (time, rest) = l.strip_prefix('(')?.split_once(')')?;
            let data = rest.split_whitespace().nth(1)?.strip_prefix("080#")?;
            let bytes: Vec<u8> = (0..data.len() / 2)
                .map(|i| u8::from_str_radix(&data[2 * i..2 * i + 2], 16).unwrap())
                .collect();
            let Ok(r) = Message::decode(&CanFrame::standard(0x080, &bytes)?) else {
                return None;
            };
            let Message::MotorCommand(c) = r.message else {
                return None;
            };
            let (s, us) = time.split_once('.')?;
            let t = s.parse::<u64>().ok()? * 1_000_000 + us.parse::<u64>().ok()?;
            Some((t, [c.rear_hip_torque, c.front_hip_torque, c.spine_torque]))
        })
        .collect();
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut checked = 0;
    for row in csv.lines().skip(1) {
        let cols: Vec<&str> = row.split(',').collect();
        let t = (cols[0].parse::<f64>().unwrap() * 1e6).round() as u64;
        let torques: [f32; 3] = core::array::from_fn(|k| cols[17 + k].parse().unwrap());
        if torques == [0.0; 3] {
            continue;
        }
        checked += 1;
        assert!(
            commands
                .iter()
                .any(|(at, c)| *at <= t && t - *at <= 1500 && *c == torques),
            "{what}: torques {torques:?} at {t} us without a command of the last 1.5 ms"
        );
    }
    checked
}

type Stats = std::collections::HashMap<String, u64>;

#[test]
fn real_time_bounds_for_over_two_seconds_and_reports_latency() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let Some(v) = env() else { return };
    let (stdout, stats, out) = real_time_run(&v, "realtime", 10, &[]);
    // The run completed its 10 steps (simulate() checks the status).
    let (cycles, p50, p99, max, misses) = realtime_figures(&stdout);
    assert!(cycles >= 2000, "{cycles} cycles: under 2 s");
    eprintln!(
        "real time, timing figures (not asserted): latency p50 {p50} us, p99 {p99} us, max {max} us, {misses} deadline misses of {cycles} cycles"
    );
    assert_real_time_invariants("real time", &stats, &out, false);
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
    // (fault, direction, the firmware refuses frames, the safe state is
    // expected, the frames are corrupted on purpose)
    let cases = [
        ("silence@500+20", "to-firmware", false, true, false),
        ("drop:LegSensors@500+20", "to-firmware", false, true, false),
        ("corrupt:Imu@500+20", "to-firmware", true, true, true),
        ("replay@500+20", "to-firmware", true, false, false),
        ("replay=15@500+20", "to-firmware", true, false, false),
        ("duplicate@500+200", "to-firmware", true, false, false),
        ("unknown@500+200", "to-firmware", true, false, true),
        ("delay=5@500+20", "to-firmware", false, true, false),
        ("silence@500+20", "to-drivers", false, false, false),
    ];
    for (fault, direction, refused, safe, corrupted) in cases {
        eprintln!("== {fault} {direction}");
        let (stdout, stats, out) = real_time_run(
            &v,
            "fault",
            6,
            &["--fault", fault, "--fault-direction", direction],
        );
        // The run completed its steps (simulate() checks the status).
        realtime_figures(&stdout);
        let what = format!("{fault} {direction}");
        assert_real_time_invariants(&what, &stats, &out, corrupted);
        if refused {
            assert!(stats["rejected"] > 0, "{what}: nothing refused");
        }
        let log = std::fs::read_to_string(out.join("bus.log")).unwrap();
        let (all_safe, all_commands) = (safe_commands(&log), command_times(&log));
        let (start, end) = fault_window(fault);
        if safe {
            assert!(stats["safe_entries"] >= 1, "{what}: no safe state");
            // The bound on the firmware's tick schedule: the safe state at
            // the latest 1.5 ms (the fallback timer's first wait) after the
            // data went stale, less the time its ticks ran late because the
            // process did not get the CPU (a timing figure).
            assert!(
                stats["max_safe_after_stale_us"] <= 1_500,
                "{what}: safe state {} us after the data went stale, on the tick schedule",
                stats["max_safe_after_stale_us"]
            );
            // Recovery: control again after the window.
            let last_safe = all_safe
                .iter()
                .copied()
                .filter(|t| (start..=end + 50_000).contains(t))
                .max()
                .unwrap_or(start);
            let back = all_commands
                .iter()
                .copied()
                .find(|t| *t > last_safe.max(end) && !all_safe.contains(t));
            assert!(back.is_some(), "{what}: no control after the fault");
            let first = all_safe.iter().copied().find(|t| *t >= start);
            eprintln!(
                "{what}: timing figures (not asserted, simulated clock): safe state from {} ms after the fault began to {:.1} ms after it ended, control back at {:.1} ms after it ended",
                first.map_or("-".into(), |f| format!("{:.1}", (f - start) as f64 / 1e3)),
                (last_safe as f64 - end as f64) / 1e3,
                (back.unwrap_or(end) as f64 - end as f64) / 1e3,
            );
        }
        let stray = all_safe
            .iter()
            .filter(|t| **t < start || **t > end + 15_000)
            .count();
        eprintln!("{what}: timing figure (not asserted): {stray} safe commands outside the fault");
        if direction == "to-drivers" {
            let line = stdout.lines().find(|l| l.starts_with("drivers:")).unwrap();
            eprintln!("{line}");
            assert!(!line.contains(" 0 ticks without a fresh command"), "{line}");
        }
    }
}

/// The window of a `KIND@START_MS+DURATION_MS` fault, µs.
fn fault_window(fault: &str) -> (u64, u64) {
    let (_, when) = fault.split_once('@').unwrap();
    let (start, duration) = when.split_once('+').unwrap();
    let ms = |s: &str| s.parse::<u64>().unwrap() * 1000;
    (ms(start), ms(start) + ms(duration))
}

/// The times (simulated µs) of every MotorCommand in a candump log.
fn command_times(log: &str) -> Vec<u64> {
    log.lines()
        .filter(|l| l.contains(" 080#"))
        .filter_map(|l| {
            let (time, _) = l.strip_prefix('(')?.split_once(')')?;
            let (s, us) = time.split_once('.')?;
            Some(s.parse::<u64>().ok()? * 1_000_000 + us.parse::<u64>().ok()?)
        })
        .collect()
}
