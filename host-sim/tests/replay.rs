//! `replay` from the command line: a `bound` log with a gap (so the
//! firmware plans) replays to the same frames bit for bit; a changed
//! command is named with its log line and exit status 4; a corrupted log
//! is refused with its line number and status 1, never a panic.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_canid-host-sim"));
    // The committed limit cycles and mesh, wherever the test runs from.
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    c
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("canid-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn replay(log: &Path, extra: &[&str]) -> Output {
    bin()
        .arg("replay")
        .arg(log)
        .args(extra)
        .output()
        .expect("runs")
}

/// A `bound` run of `steps` with a gap ahead: its bus.log.
fn recorded(dir: &Path, steps: &str) -> PathBuf {
    let out = bin()
        .args(["bound", "--steps", steps, "--gap", "0.8:0.2", "--out"])
        .arg(dir)
        .output()
        .expect("runs");
    assert!(out.status.success(), "{}", text(&out));
    dir.join("bus.log")
}

#[test]
fn a_bound_log_with_a_gap_replays_bit_for_bit_and_a_changed_command_is_named() {
    let dir = scratch("gap");
    let log = recorded(&dir, "8");
    let commands = dir.join("commands.log");
    let out = replay(&log, &["--commands", commands.to_str().expect("utf-8")]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(0), "{t}");
    assert!(t.contains("identical: every firmware frame"), "{t}");
    // The firmware searched the mesh at every apex from the gap's sight.
    assert!(
        t.contains("navigator:") && !t.contains("0 plans, 0 searches"),
        "{t}"
    );
    // The commands written are the log's firmware frames, in order.
    let logged: Vec<String> = std::fs::read_to_string(&log)
        .expect("log")
        .lines()
        .filter(|l| l.contains(" 080#") || l.contains(" 090#"))
        .map(|l| l.split(' ').nth(2).expect("frame").to_string())
        .collect();
    let replayed: Vec<String> = std::fs::read_to_string(&commands)
        .expect("commands")
        .lines()
        .map(|l| l.split(' ').nth(2).expect("frame").to_string())
        .collect();
    assert!(logged.len() > 1000, "{} frames", logged.len());
    assert_eq!(logged, replayed);

    // The last hex digit of the 500th MotorCommand changed: that frame is
    // named with its log line.
    let lines: Vec<String> = std::fs::read_to_string(&log)
        .expect("log")
        .lines()
        .map(str::to_string)
        .collect();
    let (index, _) = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.contains(" 080#"))
        .nth(500)
        .expect("500 commands");
    let mut edited = lines.clone();
    let last = edited[index].pop().expect("a byte");
    edited[index].push(if last == '0' { '1' } else { '0' });
    let edited_log = dir.join("edited.log");
    std::fs::write(&edited_log, edited.join("\n") + "\n").expect("write");
    let out = replay(&edited_log, &[]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(4), "{t}");
    assert!(t.contains("firmware frame #"), "{t}");
    assert!(t.contains(&format!("(log line {})", index + 1)), "{t}");
}

/// What is done to one line of a log.
type Corruption = Box<dyn Fn(&mut Vec<u8>)>;

#[test]
fn a_corrupted_log_is_refused_with_its_line_number() {
    let dir = scratch("bad");
    let log = recorded(&dir, "1");
    let lines: Vec<String> = std::fs::read_to_string(&log)
        .expect("log")
        .lines()
        .map(str::to_string)
        .collect();
    let cases: [(&str, Corruption); 4] = [
        (
            "a bad hex digit",
            Box::new(|l| *l.last_mut().expect("byte") = b'Z'),
        ),
        ("a cut line", Box::new(|l| l.truncate(10))),
        (
            "bytes that are not text",
            Box::new(|l| l.extend([0xFF, 0xFE])),
        ),
        ("an over-long line", Box::new(|l| l.extend([b'0'; 300]))),
    ];
    for (what, corrupt) in cases {
        let mut bytes = Vec::new();
        for (i, l) in lines.iter().enumerate() {
            let mut l = l.clone().into_bytes();
            if i == 41 {
                corrupt(&mut l);
            }
            bytes.extend(l);
            bytes.push(b'\n');
        }
        let bad = dir.join("bad.log");
        std::fs::write(&bad, &bytes).expect("write");
        let out = replay(&bad, &[]);
        let t = text(&out);
        assert_eq!(out.status.code(), Some(1), "{what}: {t}");
        assert!(t.contains("bad.log: line 42:"), "{what}: {t}");
        assert!(!t.contains("panicked"), "{what}: {t}");
    }
    let out = replay(&dir.join("missing.log"), &[]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
}

/// `lines` with every stamp from line `from` (counted from 0) on moved by
/// `shift_us` (the lines keep their order; a negative shift of one line
/// alone is a backward stamp).
fn shifted(lines: &[String], from: usize, to: usize, shift_us: i128) -> String {
    let mut out = String::new();
    for (i, l) in lines.iter().enumerate() {
        let (stamp, rest) = l.split_once(' ').expect("a stamp");
        let (secs, micros) = stamp
            .trim_matches(['(', ')'])
            .split_once('.')
            .expect("seconds.micros");
        let mut t: i128 = secs.parse::<i128>().expect("secs") * 1_000_000
            + micros.parse::<i128>().expect("micros");
        if (from..to).contains(&i) {
            t += shift_us;
        }
        out.push_str(&format!(
            "({}.{:06}) {rest}\n",
            t / 1_000_000,
            t % 1_000_000
        ));
    }
    out
}

/// `replay` of `log` with `extra`, killed after `seconds`: its status
/// (`None` if it was still running) and output.
fn replay_within(log: &Path, extra: &[&str], seconds: u64) -> (Option<i32>, String) {
    let mut child = bin()
        .arg("replay")
        .arg(log)
        .args(extra)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(seconds);
    while child.try_wait().expect("waits").is_none() {
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            return (None, format!("still running after {seconds} s"));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    (out.status.code(), text(&out))
}

#[test]
fn a_time_jump_under_the_log_clock_is_refused_with_its_line_number() {
    // Before, a log whose stamps jumped ran the fallback timer through the
    // whole gap: a jump of 1e8 s ran for ever, and with --commands held and
    // wrote every frame of it (400 MB for 1e4 s).
    let dir = scratch("jump");
    let log = recorded(&dir, "2");
    let lines: Vec<String> = std::fs::read_to_string(&log)
        .expect("log")
        .lines()
        .map(str::to_string)
        .collect();
    let n = lines.len();
    let commands = dir.join("commands.log");
    for (what, text, line) in [
        // Every stamp from line 1001 on, 1e8 s later.
        (
            "a jump of 1e8 s",
            shifted(&lines, 1000, n, 100_000_000_000_000),
            1001,
        ),
        // Just over the bound.
        ("a jump of 61 s", shifted(&lines, 1000, n, 61_000_000), 1001),
        // One line 1 s early.
        (
            "a backward stamp",
            shifted(&lines, 1500, 1501, -1_000_000),
            1501,
        ),
    ] {
        let bad = dir.join("bad.log");
        std::fs::write(&bad, text).expect("write");
        let (code, t) = replay_within(
            &bad,
            &[
                "--clock",
                "log",
                "--commands",
                commands.to_str().expect("utf-8"),
            ],
            20,
        );
        assert_eq!(code, Some(1), "{what}: {t}");
        assert!(t.contains(&format!("bad.log: line {line}:")), "{what}: {t}");
        assert!(!t.contains("panicked"), "{what}: {t}");
    }
    // A gap within the bound replays (the firmware's frames then differ:
    // the log has none in the gap), and lockstep takes no stamps at all.
    let gap = dir.join("gap.log");
    std::fs::write(&gap, shifted(&lines, 1000, n, 30_000_000)).expect("write");
    let (code, t) = replay_within(&gap, &["--clock", "log"], 20);
    assert_eq!(code, Some(4), "{t}");
    let jump = dir.join("jump.log");
    std::fs::write(&jump, shifted(&lines, 1000, n, 100_000_000_000_000)).expect("write");
    let (code, t) = replay_within(&jump, &[], 20);
    assert_eq!(code, Some(0), "{t}");
}

/// A sink that keeps the longest single write it was given.
#[derive(Default)]
struct LargestWrite {
    largest: usize,
    total: usize,
}

impl std::io::Write for LargestWrite {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.largest = self.largest.max(buf.len());
        self.total += buf.len();
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn the_commands_of_a_long_silence_are_written_as_they_come() {
    // Before, the frames of one log line were held until the next line: a
    // silence of 30 s (30 000 timer ticks) was one write of a megabyte.
    use canid_firmware::replay::ReplayClock;
    use canid_host_sim::replay::{replay_log, replay_node, ReplayFirmware};
    let dir = scratch("silence");
    let log = recorded(&dir, "2");
    let lines: Vec<String> = std::fs::read_to_string(&log)
        .expect("log")
        .lines()
        .map(str::to_string)
        .collect();
    let text = shifted(&lines, 1000, lines.len(), 30_000_000);
    let (node, clock) = replay_node(ReplayFirmware {
        plan: vec![],
        navigator: None,
        clock: ReplayClock::Log,
    })
    .expect("node");
    let mut sink = LargestWrite::default();
    let outcome = replay_log(
        Path::new("silence.log"),
        text.as_bytes(),
        node,
        clock,
        Some(&mut sink),
    )
    .expect("replays");
    assert!(outcome.summary.produced > 30_000, "{:?}", outcome.summary);
    assert!(sink.total > 1_000_000, "{} bytes", sink.total);
    assert!(
        sink.largest <= 70_000,
        "one write of {} bytes",
        sink.largest
    );
}

#[test]
fn a_log_without_firmware_frames_has_nothing_to_compare() {
    // Before, these printed "identical: every firmware frame of the log,
    // bit for bit" and exited 0.
    let dir = scratch("nothing");
    std::fs::create_dir_all(&dir).expect("dir");
    let foreign = dir.join("foreign.log");
    std::fs::write(
        &foreign,
        (0..100_000u64)
            .map(|k| {
                format!(
                    "({}.{:06}) can0 7F0#DEADBEEF\n",
                    k / 1000,
                    (k % 1000) * 1000
                )
            })
            .collect::<String>(),
    )
    .expect("write");
    // The sensor frames of a run without the firmware's.
    let log = recorded(&dir.join("run"), "1");
    let sensors: String = std::fs::read_to_string(&log)
        .expect("log")
        .lines()
        .filter(|l| !(l.contains(" 080#") || l.contains(" 090#")))
        .map(|l| format!("{l}\n"))
        .collect();
    let sensors_only = dir.join("sensors.log");
    std::fs::write(&sensors_only, sensors).expect("write");
    for log in [Path::new("/dev/null"), &foreign, &sensors_only] {
        for clock in ["lockstep", "log"] {
            let out = replay(log, &["--clock", clock]);
            let t = text(&out);
            assert_eq!(out.status.code(), Some(5), "{}: {t}", log.display());
            assert!(t.contains("no firmware frames in the log"), "{t}");
            assert!(!t.contains("identical:"), "{t}");
        }
    }
}
