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
