//! The firmware on an emulated Cortex-M4: a `bound` log with two gaps
//! ahead (so that the firmware plans) is replayed by
//! `canid-firmware-replay` under `qemu-system-arm -machine netduinoplus2`
//! (the STM32F405, 168 MHz, 1 MiB flash, 128 KiB RAM) through the same
//! `FirmwareNode` and the board's planner. Its frames must be the log's,
//! bit for bit, and its digest of the f32 commands the host replay's. The
//! instructions per control tick and per apex planning are counted
//! (`-icount shift=0`: one instruction per ns; SysTick at 168 MHz) and
//! printed (`-- --nocapture`).
//!
//! Needs `qemu-system-arm` (Debian: `apt-get install qemu-system-arm`) and
//! the `thumbv7em-none-eabihf` target; `scripts/test-all` installs both.
//! Without them the tests fail, unless `CANID_QEMU_SKIP=1` (a developer
//! machine) skips them.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used, clippy::panic, clippy::unwrap_used)]

use canid_firmware::capacity::PlannerCapacity;
use canid_firmware::replay::{sent_by_firmware, ReplayClock};
use canid_firmware::PlanMode;
use canid_firmware_host::navigator_with;
use canid_host_sim::output::candump_lines;
use canid_host_sim::replay::{replay_log, replay_node, ReplayFirmware};
use canid_plant::{Gap, Terrain};
use canid_shared::protocol::candump::parse_line;
use canid_tests::{committed_table, gap_closed_loop};
use std::path::{Path, PathBuf};
use std::process::Command;

/// QEMU's clock under `-icount shift=0` is one ns per instruction; SysTick
/// counts the netduinoplus2's 168 MHz core clock.
const INSTRUCTIONS_PER_COUNT: f64 = 1e9 / 168e6;

/// Instructions in one 1 ms control period at 168 MHz and one per cycle.
const PERIOD_INSTRUCTIONS: f64 = 168_000.0;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `Some(qemu)`, `None` when told to skip, or a failure saying what is missing.
fn qemu() -> Option<PathBuf> {
    let qemu = std::env::var_os("CANID_QEMU").map_or_else(|| "qemu-system-arm".into(), Into::into);
    let runs = Command::new(&qemu)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if runs {
        return Some(qemu);
    }
    if std::env::var("CANID_QEMU_SKIP").is_ok_and(|v| v == "1") {
        eprintln!(
            "SKIPPED (CANID_QEMU_SKIP=1): {} does not run",
            qemu.display()
        );
        return None;
    }
    panic!(
        "{} does not run: install it (apt-get install qemu-system-arm; scripts/test-all does), name it with CANID_QEMU, or set CANID_QEMU_SKIP=1 to skip the emulated-target tests on a developer machine",
        qemu.display()
    );
}

/// Builds the emulated firmware (a no-op when it is up to date).
fn firmware_elf() -> PathBuf {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(workspace())
        .args([
            "build",
            "-p",
            "canid-firmware-emulated",
            "--target",
            "thumbv7em-none-eabihf",
            "--release",
            "--locked",
        ])
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "building canid-firmware-replay failed (rustup target add thumbv7em-none-eabihf?):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let target_dir = std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| workspace().join("target"), PathBuf::from);
    target_dir.join("thumbv7em-none-eabihf/release/canid-firmware-replay")
}

/// A two-gap run with the board's planner, as `bound --gap 0.8:0.2 --gap
/// 1.8:0.15 --planner-nodes 2048 --steps 8` records it: its bus.log. The
/// firmware plans across both gaps (TerrainBeyond) from the first apex.
fn recorded_log() -> String {
    let navigator = navigator_with(
        committed_table().expect("table"),
        canid_firmware::NavigatorPolicy::default(),
        PlanMode::Replan,
        PlannerCapacity::BOARD,
    );
    let mut cl = gap_closed_loop(0.8, 0.2)
        .expect("closed loop")
        .with_navigator(navigator)
        .with_bus_log();
    let first = cl.sim.terrain.gaps()[0];
    cl.sim.terrain = Terrain::with_gaps(vec![
        first,
        Gap {
            start: first.start + 1.0,
            width: 0.15,
        },
    ]);
    for _ in 0..8 {
        cl.run_step().expect("bounds on");
    }
    let mut log = String::new();
    candump_lines(&mut log, cl.bus_log.as_deref().expect("log"), "loopback");
    log
}

/// The host replay's summary of `log`, with the board's planner.
fn host_replay(log: &str) -> canid_firmware::replay::ReplaySummary {
    let navigator = navigator_with(
        committed_table().expect("table"),
        canid_firmware::NavigatorPolicy::default(),
        PlanMode::Replan,
        PlannerCapacity::BOARD,
    );
    let (node, clock) = replay_node(ReplayFirmware {
        plan: vec![],
        navigator: Some(navigator),
        clock: ReplayClock::Lockstep,
    })
    .expect("node");
    replay_log(Path::new("bus.log"), log.as_bytes(), node, clock, None)
        .expect("replays")
        .summary
}

struct Emulated {
    success: bool,
    stdout: String,
    stderr: String,
}

/// Runs the emulated firmware on `log` in a scratch directory.
fn emulate(qemu: &Path, elf: &Path, name: &str, log: &[u8]) -> Emulated {
    let dir = std::env::temp_dir().join(format!("canid-emulated-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    std::fs::write(dir.join("bus.log"), log).expect("write");
    let out = Command::new(qemu)
        .current_dir(&dir)
        .args([
            "-cpu",
            "cortex-m4",
            "-machine",
            "netduinoplus2",
            "-nographic",
        ])
        .args(["-icount", "shift=0,align=off,sleep=off"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .arg("-kernel")
        .arg(elf)
        .output()
        .expect("qemu runs");
    let _ = std::fs::remove_dir_all(&dir);
    Emulated {
        success: out.status.success(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// `key=value` of a result line.
fn field(line: &str, key: &str) -> String {
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
        .unwrap_or_else(|| panic!("no {key} in {line}"))
        .to_string()
}

fn percentile(sorted: &[u32], p: f64) -> u32 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[test]
fn the_emulated_firmware_replays_a_gap_log_bit_for_bit_within_its_time() {
    let Some(qemu) = qemu() else { return };
    let elf = firmware_elf();
    let log = recorded_log();
    let host = host_replay(&log);
    assert!(host.identical(), "host replay: {host:?}");
    let run = emulate(&qemu, &elf, "gap", log.as_bytes());
    assert!(run.success, "{}\n{}", run.stdout, run.stderr);

    // Its frames are the log's firmware frames, in order, bit for bit.
    let logged: Vec<_> = log
        .lines()
        .map(|l| parse_line(l).unwrap().frame)
        .filter(sent_by_firmware)
        .collect();
    let emulated: Vec<_> = run
        .stdout
        .lines()
        .filter(|l| l.starts_with('('))
        .map(|l| parse_line(l).unwrap().frame)
        .collect();
    assert!(logged.len() > 1500, "{} firmware frames", logged.len());
    assert_eq!(emulated.len(), logged.len());
    if let Some(i) = (0..logged.len()).find(|&i| emulated[i] != logged[i]) {
        panic!(
            "firmware frame #{i}: log {:?}, emulated {:?}",
            logged[i], emulated[i]
        );
    }
    let summary = run
        .stdout
        .lines()
        .find(|l| l.starts_with("summary "))
        .expect("summary");
    assert_eq!(field(summary, "identical"), "1", "{summary}");
    // The f32 commands before the codec: the same bits on both machines.
    assert_eq!(
        field(summary, "digest"),
        format!("{:016x}", host.command_digest)
    );

    // The firmware planned (searched the mesh) at the apexes in view of the gap.
    let counts = |kind: &str| -> Vec<u32> {
        let mut v: Vec<u32> = run
            .stdout
            .lines()
            .filter_map(|l| l.strip_prefix(kind))
            .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
            .collect();
        v.sort_unstable();
        v
    };
    let (ticks, plans) = (counts("tick "), counts("plan "));
    assert!(
        ticks.len() > 1500 && !plans.is_empty(),
        "{} ticks, {} plans",
        ticks.len(),
        plans.len()
    );
    let instr = |c: u32| f64::from(c) * INSTRUCTIONS_PER_COUNT;
    let (tick_p50, tick_max) = (
        instr(percentile(&ticks, 0.5)),
        instr(*ticks.last().unwrap()),
    );
    let (plan_p50, plan_max) = (
        instr(percentile(&plans, 0.5)),
        instr(*plans.last().unwrap()),
    );
    let ram = run
        .stdout
        .lines()
        .find(|l| l.starts_with("ram "))
        .expect("ram");
    // The log lines that only fed the inbox (a sensor frame checked and
    // stored, no tick): `frames n=N max=M sum=S` in SysTick counts.
    let frames_line = run
        .stdout
        .lines()
        .find_map(|l| l.strip_prefix("frames "))
        .expect("the replay's frames line");
    let frame_field = |name: &str| -> f64 {
        frames_line
            .split_whitespace()
            .find_map(|f| f.strip_prefix(name)?.strip_prefix('='))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no {name}= in the frames line: {frames_line}"))
    };
    let (frames, frame_max, frame_sum) = (frame_field("n"), frame_field("max"), frame_field("sum"));
    assert!(frames > 1000.0, "{frames} frames fed the inbox alone");
    println!(
        "emulated STM32F405 (QEMU netduinoplus2, -icount shift=0), {} control ticks, {} apex plannings:",
        ticks.len(),
        plans.len()
    );
    println!(
        "  control tick: p50 {tick_p50:.0} instructions ({:.1}% of 1 ms at 168 MHz), max {tick_max:.0} ({:.1}%)",
        100.0 * tick_p50 / PERIOD_INSTRUCTIONS,
        100.0 * tick_max / PERIOD_INSTRUCTIONS
    );
    println!(
        "  apex work (a tick with an A* search or a table scan alone): p50 {plan_p50:.0} instructions ({:.2} ms at 168 MHz), max {plan_max:.0} ({:.2} ms)",
        plan_p50 / PERIOD_INSTRUCTIONS,
        plan_max / PERIOD_INSTRUCTIONS
    );
    println!(
        "  one received frame (inbox only): mean {:.0} instructions, max {:.0}, over {frames:.0}",
        frame_sum / frames * INSTRUCTIONS_PER_COUNT,
        frame_max * INSTRUCTIONS_PER_COUNT
    );
    println!("  {ram}");
    // A regression bound, not the goal: the goal of 5% of the period is not
    // met (libm's sinf/cosf compute in f64, which the M4F emulates in
    // software; the figures are in docs/board.md). The longest planning is
    // under a fifth of a step (0.25 s).
    assert!(tick_max < 0.15 * PERIOD_INSTRUCTIONS, "tick max {tick_max}");
    assert!(
        plan_max < 0.2 * 250.0 * PERIOD_INSTRUCTIONS,
        "plan max {plan_max}"
    );
    // The stack stayed within its room, with a margin.
    let (used, room): (usize, usize) = (
        field(ram, "stack_used").parse().unwrap(),
        field(ram, "stack_room").parse().unwrap(),
    );
    assert!(used + 1024 <= room, "{ram}");
}

#[test]
fn the_emulated_firmware_refuses_a_corrupted_log_with_its_line_number() {
    let Some(qemu) = qemu() else { return };
    let elf = firmware_elf();
    let mut bytes = Vec::new();
    for i in 0..60 {
        let line = match i {
            41 => "(0.005000) loopback 12G#00".to_string(),
            _ => format!("(0.{:06}) loopback 7FF#", i * 1000),
        };
        bytes.extend(line.bytes());
        bytes.push(b'\n');
    }
    let run = emulate(&qemu, &elf, "bad", &bytes);
    assert!(!run.success, "{}", run.stdout);
    assert!(
        run.stdout.contains("error: bus.log line 42:"),
        "{}\n{}",
        run.stdout,
        run.stderr
    );
    assert!(!run.stdout.contains("panic") && !run.stderr.contains("panic"));
    let run = emulate(&qemu, &elf, "binary", &[0xFF; 300]);
    assert!(
        !run.success && run.stdout.contains("error: bus.log line 1:"),
        "{}",
        run.stdout
    );
}
