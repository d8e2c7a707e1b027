//! The main job from the command line: it runs, writes its files, is
//! deterministic, and refuses bad input with a clear message.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_canid-host-sim"));
    // The committed limit cycles, wherever the test runs from.
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    c
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("canid-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn bound_prints_a_table_and_writes_csv_png_and_gif_deterministically() {
    let (a, b) = (scratch("a"), scratch("b"));
    for dir in [&a, &b] {
        let out = bin()
            .args(["bound", "--steps", "4", "--out"])
            .arg(dir)
            .output()
            .expect("runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            stdout.lines().filter(|l| l.contains(" u1 ")).count(),
            4,
            "{stdout}"
        );
        assert!(stdout.contains("real time"), "{stdout}");
        // The energy ledger's line: the balance closes to the fast
        // integrator's error in energy.
        let ledger = stdout
            .lines()
            .find(|l| l.starts_with("energy: "))
            .expect("the ledger's line");
        let relative: f64 = ledger
            .rsplit_once('(')
            .and_then(|(_, r)| r.split_whitespace().next())
            .and_then(|r| r.parse().ok())
            .expect("a relative residual");
        assert!(relative < 1e-4, "{ledger}");
    }
    let csv_a = std::fs::read(a.join("trajectory.csv")).expect("csv");
    let csv_b = std::fs::read(b.join("trajectory.csv")).expect("csv");
    assert!(csv_a.len() > 100_000, "{} bytes", csv_a.len());
    assert_eq!(csv_a, csv_b, "two runs gave different trajectories");
    let png = std::fs::read(a.join("bound.png")).expect("png");
    assert_eq!(&png[1..4], b"PNG");
    let gif_a = std::fs::read(a.join("bound.gif")).expect("gif");
    let gif_b = std::fs::read(b.join("bound.gif")).expect("gif");
    assert_eq!(&gif_a[..6], b"GIF89a");
    assert!(gif_a == gif_b, "two runs gave different animations");
}

#[test]
fn a_gap_under_the_feet_ends_the_run_with_the_reason_and_status_3() {
    let dir = scratch("gap");
    let out = bin()
        // 1 m is wider than any plan the mesh has (see the sweep).
        .args(["bound", "--steps", "10", "--gap", "1.0:1.0", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("FELL") && stdout.contains("gap"),
        "{stdout}"
    );
    assert!(
        dir.join("trajectory.csv").exists(),
        "the partial run is still written"
    );
}

#[test]
fn bad_arguments_are_refused_with_a_clear_message() {
    let plan_66 = vec!["u1"; 66].join(",");
    #[allow(non_snake_case)]
    let PLAN_66 = plan_66.as_str();
    for (args, expect) in [
        (vec!["bound", "--gap", "1.0"], "X_NEAR:WIDTH"),
        (vec!["bound", "--gap", "x:0.3"], "not a number"),
        (vec!["bound", "--gap", "1.0:-2"], "WIDTH"),
        (vec!["bound", "--gap", "inf:0.3"], "X_NEAR"),
        (vec!["bound", "--steps", "0"], "steps"),
        (vec!["bound", "--timing", "realtime"], "--can"),
        (
            vec!["bound", "--can", "vcan0", "--time-scale", "2"],
            "time scale",
        ),
        (vec!["bound", "--fault", "melt@1+2"], "KIND"),
        (
            vec!["bound", "--fault", "drop:Bogus@1+2"],
            "not a canid message",
        ),
        (
            vec!["bound", "--fault", "silence@nan+2"],
            "not a number of ms",
        ),
        (vec!["bound", "--fault", "silence:Imu@1+2"], "drop:Imu"),
        (
            vec!["bound", "--fault", "drop:MotorCommand@1+2"],
            "to-drivers",
        ),
        (
            vec![
                "bound",
                "--fault",
                "drop:Imu@1+2",
                "--fault-direction",
                "to-drivers",
            ],
            "to-firmware",
        ),
        (
            vec!["bound", "--answer-timeout-ms", "0", "--can", "x"],
            "answer-timeout-ms",
        ),
        (vec!["bound", "--plan", "u1,warp"], "unknown controller"),
        (vec!["bound", "--animation-speed", "0"], "animation speed"),
        (vec!["bound", "--animation-speed", "-1"], "animation speed"),
        (
            vec!["bound", "--animation-speed", "1000"],
            "animation speed",
        ),
        (vec!["bound", "--animation-speed", "NaN"], "animation speed"),
        (vec!["bound", "--animation-speed", "inf"], "animation speed"),
        (vec!["bound", "--animation-speed", "fast"], "not a number"),
        (vec!["bound", "--animation-speed", ""], "not a number"),
        (
            vec!["bound", "--animation-speed", "0.5", "--no-animation"],
            "--no-animation",
        ),
        (
            vec![
                "bound",
                "--steps",
                "100000",
                "--limit-cycles",
                "/nonexistent",
            ],
            "10000",
        ),
        (vec!["bound", "--plan", &PLAN_66], "at most 65"),
        (vec!["bound", "--can", "vcan0", "--plan", "u1"], "--plan"),
        (vec!["bound", "--plan", "u1", "--open-loop"], "--open-loop"),
        (vec!["bound", "--plan", "u1", "--mesh", "x.mesh"], "--mesh"),
        (vec!["bound", "--plant-set", "bogus=1"], "bogus"),
        (vec!["bound", "--plant-set", "latency_ms"], "latency_ms"),
        (vec!["bound", "--plant-set", "latency_ms=-1"], "latency_ms"),
        (vec!["bound", "--plant-set", "latency_ms=nan"], "latency_ms"),
        (vec!["bound", "--plant-set", "latency_ms=100"], "latency_ms"),
        (vec!["bound", "--plant-set", "k1=stiff"], "k1"),
        (vec!["bound", "--plant-scale", "m9=1.1"], "m9"),
        (vec!["bound", "--plant-scale", "k1=0"], "k1"),
        (vec!["bound", "--plant-scale", "m1=1e308"], "m1"),
        (vec!["bound", "--plant-set", "m1=1e-9"], "m1"),
        (
            vec!["bound", "--plant-set", "noise.hip_height.std=-1"],
            "hip_height",
        ),
        (
            vec!["bound", "--plant-set", "noise.hip_heigth.std=1"],
            "hip_heigth",
        ),
        (
            vec!["bound", "--plant-set", "motor.knee.torque_limit=1"],
            "knee",
        ),
        (vec!["bound", "--plant-set", "friction_mu=0"], "friction_mu"),
        (
            vec!["bound", "--plant-set", "friction_mu=-0.5"],
            "friction_mu",
        ),
        (
            vec!["bound", "--can", "vcan0", "--mesh", "x.mesh"],
            "--mesh",
        ),
        (
            vec!["bound", "--can", "vcan0", "--open-loop"],
            "--open-loop",
        ),
        (
            vec!["bound", "--can", "vcan0", "--fault", "drop@1+2"],
            "--timing realtime",
        ),
        (vec!["jump"], "unrecognized subcommand"),
    ] {
        let out = bin().args(&args).output().expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
    }
}

#[test]
fn the_longest_plan_runs() {
    let dir = scratch("plan-65");
    let plan = vec!["f+2"; 65].join(",");
    let out = bin()
        .args(["bound", "--steps", "1", "--plan", &plan, "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_plan_over_a_gap_runs_as_given() {
    // Before, the navigator replaced --plan at the first apex with a gap in
    // range, and the run showed the planner's steps, not the user's.
    let dir = scratch("plan-gap");
    let out = bin()
        .args([
            "bound",
            "--steps",
            "4",
            "--gap",
            "0.85:0.6",
            "--plan",
            "f+2,fl+10,f-2,u1",
            "--no-animation",
            "--out",
        ])
        .arg(&dir)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(
        stdout.contains("running --plan over the terrain"),
        "{stdout}"
    );
    let controllers: Vec<&str> = stdout
        .lines()
        .filter_map(|l| {
            let mut words = l.split_whitespace();
            words.next()?.parse::<u32>().ok()?;
            words.nth(1)
        })
        .collect();
    // The planner's own steps here differ (open loop's plan is f+2, fl+10,
    // f-2, rl+5 under the sequence rule; its fourth was fl-5 before).
    assert_eq!(controllers, ["f+2", "fl+10", "f-2", "u1"], "{stdout}");
}

#[test]
fn an_unwritable_output_is_found_before_the_run() {
    let dir = scratch("unwritable");
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("a-file");
    std::fs::write(&file, "").expect("write");
    let out = bin()
        .args(["bound", "--steps", "3", "--out"])
        .arg(file.join("run"))
        .output()
        .expect("runs");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("cannot write") && stderr.contains("a-file"),
        "{stderr}"
    );
    assert!(!stdout.contains(" u1 "), "it ran first:\n{stdout}");
}

#[test]
fn a_fall_exits_3_even_when_the_outputs_cannot_be_written() {
    for (steps, gap, status) in [("10", "1.0:1.0", 3), ("2", "30:0.1", 1)] {
        let dir = scratch(&format!("full-{status}"));
        std::fs::create_dir_all(&dir).expect("dir");
        // Every write to the trajectory fails: no space left on device.
        std::os::unix::fs::symlink("/dev/full", dir.join("trajectory.csv")).expect("symlink");
        let out = bin()
            .args(["bound", "--steps", steps, "--gap", gap, "--out"])
            .arg(&dir)
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(status), "{stderr}");
        assert!(stderr.contains("trajectory.csv"), "{stderr}");
    }
}

#[test]
fn the_trajectory_and_the_bus_log_are_written_as_the_run_goes() {
    let dir = scratch("streamed");
    let mut child = bin()
        .args(["bound", "--steps", "4000", "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("runs");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let size = |name: &str| std::fs::metadata(dir.join(name)).map_or(0, |m| m.len());
    let grew = loop {
        if size("trajectory.csv") > 4_000_000 && size("bus.log") > 2_000_000 {
            break child.try_wait().expect("waits").is_none();
        }
        if child.try_wait().expect("waits").is_some() || std::time::Instant::now() > deadline {
            break false;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let _ = child.kill();
    let _ = child.wait();
    assert!(grew, "the files did not grow while the run went on");
}

#[test]
fn a_command_fault_towards_the_drivers_runs() {
    let dir = scratch("fault-drivers");
    let out = bin()
        .args([
            "bound",
            "--steps",
            "2",
            "--fault",
            "drop:MotorCommand@100+20",
        ])
        .args(["--fault-direction", "to-drivers", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 20 commands dropped: the drivers went without a fresh one.
    assert!(
        stdout.contains("MotorCommand ToDrivers from 100 ms for 20 ms: 20 frames touched"),
        "{stdout}"
    );
}

#[test]
fn a_missing_or_corrupt_limit_cycle_file_is_an_error_not_a_panic() {
    let dir = scratch("lc");
    std::fs::create_dir_all(&dir).expect("dir");
    let corrupt = dir.join("corrupt.json");
    std::fs::write(&corrupt, "[{\"name\": \"u1\", \"conv").expect("write");
    for (file, expect) in [
        (dir.join("missing.json"), "cannot read"),
        (corrupt, "not a limit-cycle file"),
    ] {
        let out = bin()
            .args(["bound", "--steps", "1", "--limit-cycles"])
            .arg(&file)
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(expect), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

/// Runs `args` under a 4 GB address-space limit and a deadline: an
/// unbounded read of /dev/zero would abort (or run for ever) instead of
/// exiting with a message.
fn run_bounded(bin: &str, args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 4000000; exec \"$0\" \"$@\"")
        .arg(bin)
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    loop {
        if let Some(status) = child.try_wait().expect("waits") {
            let mut stderr = String::new();
            use std::io::Read as _;
            let _ = child
                .stderr
                .take()
                .map(|mut e| e.read_to_string(&mut stderr));
            return (status.code(), stderr);
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            return (None, "did not finish within 30 s".into());
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

#[test]
fn inputs_larger_than_their_budget_are_refused_not_read_for_ever() {
    let bin = env!("CARGO_BIN_EXE_canid-host-sim");
    for args in [
        [
            "bound",
            "--steps",
            "1",
            "--gap",
            "1.2:0.4",
            "--mesh",
            "/dev/zero",
        ],
        [
            "bound",
            "--steps",
            "1",
            "--limit-cycles",
            "/dev/zero",
            "--out",
            "/tmp/x",
        ],
    ] {
        let (code, stderr) = run_bounded(bin, &args);
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains("budget"), "{args:?}: {stderr}");
    }
}

#[test]
fn a_corrupt_mesh_table_is_refused_with_the_reason() {
    let dir = scratch("mesh");
    std::fs::create_dir_all(&dir).expect("dir");
    let good = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../mesh-tables/tables/canid8.mesh"
    ))
    .expect("table");
    let mut bad = good.clone();
    bad[1000] ^= 0x40;
    let corrupt = dir.join("corrupt.mesh");
    std::fs::write(&corrupt, &bad).expect("write");
    let truncated = dir.join("truncated.mesh");
    std::fs::write(&truncated, &good[..good.len() / 2]).expect("write");
    for (file, expect) in [(corrupt, "checksum"), (truncated, "length")] {
        let out = bin()
            .args(["bound", "--steps", "1", "--gap", "1.0:0.2", "--mesh"])
            .arg(&file)
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(expect), "{stderr}");
    }
}

/// The last tick's time in a run's trajectory.csv, s.
fn last_tick_time(dir: &std::path::Path) -> f64 {
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    let last = csv.lines().last().expect("rows");
    last.split(',')
        .next()
        .expect("time")
        .parse()
        .expect("a number")
}

/// The GIF at `path` decoded by the `gif` crate: its size and each frame's
/// delay, cs (every frame decoded, so a broken one fails here).
fn decode_gif(path: &std::path::Path) -> ((u16, u16), Vec<u16>) {
    let file = std::fs::File::open(path).expect("a GIF");
    let mut decoder = gif::DecodeOptions::new()
        .read_info(std::io::BufReader::new(file))
        .expect("a GIF header");
    let size = (decoder.width(), decoder.height());
    let mut delays = Vec::new();
    while let Some(frame) = decoder.read_next_frame().expect("a frame that decodes") {
        assert!(
            frame.left + frame.width <= size.0 && frame.top + frame.height <= size.1,
            "a frame outside the image"
        );
        delays.push(frame.delay);
    }
    (size, delays)
}

#[test]
fn bound_writes_an_animation_of_the_expected_frames_and_duration() {
    use canid_host_sim::animation::{END_HOLD_CS, FPS, HEIGHT, WIDTH};
    for (speed, name) in [("1", "gif-1"), ("0.25", "gif-quarter")] {
        let dir = scratch(name);
        let out = bin()
            .args(["bound", "--steps", "2", "--animation-speed", speed, "--out"])
            .arg(&dir)
            .output()
            .expect("runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{stdout}");
        assert!(stdout.contains("bound.gif"), "{stdout}");
        // A frame every speed / 30 s of simulated time from 0 to the last
        // tick, 30 frames a second, the last one held 1 s.
        let speed: f64 = speed.parse().expect("a number");
        let end = last_tick_time(&dir);
        let frames = (end * FPS as f64 / speed + 1e-9).floor() as usize + 1;
        let (size, delays) = decode_gif(&dir.join("bound.gif"));
        assert_eq!(size, (WIDTH as u16, HEIGHT as u16), "{speed}x: size");
        assert_eq!(delays.len(), frames, "{speed}x: frames");
        let playback: f64 = delays.iter().map(|&d| d as f64 / 100.0).sum();
        let expected = (frames - 1) as f64 / FPS as f64 + END_HOLD_CS as f64 / 100.0;
        assert!(
            (playback - expected).abs() < 0.006,
            "{speed}x: plays {playback} s, expected {expected} s"
        );
        // And that is the simulated time at the speed, to within a frame.
        let simulated = (end / speed) + END_HOLD_CS as f64 / 100.0;
        assert!(
            (playback - simulated).abs() < 1.0 / FPS as f64,
            "{speed}x: plays {playback} s for {end} s simulated"
        );
    }
    let dir = scratch("no-gif");
    let out = bin()
        .args(["bound", "--steps", "1", "--no-animation", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    assert!(out.status.success());
    assert!(dir.join("bound.png").exists());
    assert!(
        !dir.join("bound.gif").exists(),
        "--no-animation wrote a GIF"
    );
}

#[test]
fn every_binary_tells_its_version_and_its_exit_codes() {
    let out = bin().arg("--version").output().expect("runs");
    assert!(out.status.success());
    let version = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        version.trim(),
        concat!("canid-host-sim ", env!("CARGO_PKG_VERSION"))
    );
    for args in [&["--help"][..], &["bound", "--help"], &["replay", "--help"]] {
        let out = bin().args(args).output().expect("runs");
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{args:?}");
        for code in [
            "0  ",
            "1  ",
            "2  ",
            "3  the robot fell",
            "4  the replayed",
            "5  no firmware frames",
            "130 ",
            "143 ",
        ] {
            assert!(help.contains(code), "{args:?}: no '{code}' in\n{help}");
        }
    }
}

#[test]
fn bound_from_another_folder_reads_the_committed_inputs() {
    // The default limit cycles and mesh table are the workspace's, not
    // paths relative to wherever the user stands.
    let dir = scratch("elsewhere");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let out = Command::new(env!("CARGO_BIN_EXE_canid-host-sim"))
        .current_dir(&dir)
        .args([
            "bound",
            "--steps",
            "2",
            "--gap",
            "2.0:0.1",
            "--no-animation",
            "--out",
            "run",
        ])
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("canid8.mesh"), "{stdout}");
    // The output stays where the user asked, in the current folder.
    assert!(dir.join("run/trajectory.csv").is_file());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_start_state_that_is_not_physical_is_refused_with_the_reason() {
    // The committed u1 record changed one field at a time: each is refused
    // before the run (exit 1, the reason named), none runs into a fall at
    // t = 0 or runs on from a state no robot is in.
    let dir = scratch("unphysical");
    std::fs::create_dir_all(&dir).expect("dir");
    let committed = concat!(env!("CARGO_MANIFEST_DIR"), "/../results/limit-cycles.json");
    let text = std::fs::read_to_string(committed).expect("committed limit cycles");
    let records: serde_json::Value = serde_json::from_str(&text).expect("json");
    let u1 = |records: &mut serde_json::Value| -> serde_json::Value {
        records
            .as_array_mut()
            .and_then(|a| a.iter_mut().find(|r| r["name"] == "u1"))
            .expect("u1")
            .take()
    };
    let y1 = records[0]["fixed_point"]["y1"].as_f64().expect("y1");
    type Change = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Change, &str)> = vec![
        (
            "x1_dot",
            Box::new(|r| r["fixed_point"]["x1_dot"] = 1e308.into()),
            "x1_dot = 1e308 m/s is outside",
        ),
        (
            "y1",
            Box::new(|r| r["fixed_point"]["y1"] = (-1.0).into()),
            "y1 = -1.0000 m is outside",
        ),
        (
            "th1",
            Box::new(|r| r["fixed_point"]["th1"] = 1e6.into()),
            "th1 = 1e6 rad is outside",
        ),
        (
            "low",
            // 30% below the apex height: the front toe some 60 mm in the floor.
            Box::new(move |r| r["fixed_point"]["y1"] = (0.7 * y1).into()),
            "mm below the ground",
        ),
        (
            "unstable",
            Box::new(|r| r["stable"] = false.into()),
            "is not stable",
        ),
        (
            "short-u",
            Box::new(|r| r["u_deg"] = serde_json::json!([-59.5])),
            "not a limit-cycle file",
        ),
        (
            "huge-u",
            Box::new(|r| r["u_deg"][0] = 1e308.into()),
            "but u1 is [-59.5, -66.5, 86.0] deg",
        ),
    ];
    for (name, change, expect) in cases {
        let mut changed = records.clone();
        let mut record = u1(&mut changed);
        change(&mut record);
        let file = dir.join(format!("{name}.json"));
        std::fs::write(&file, serde_json::Value::Array(vec![record]).to_string()).expect("write");
        let out = bin()
            .args(["bound", "--steps", "1", "--no-animation", "--out"])
            .arg(dir.join("out"))
            .arg("--limit-cycles")
            .arg(&file)
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(stderr.contains(expect), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
}

#[test]
fn a_mesh_table_is_read_and_checked_without_a_gap() {
    // Before, --mesh was read only with a --gap: a missing or corrupt table
    // ran (exit 0) until a gap came.
    let dir = scratch("mesh-no-gap");
    std::fs::create_dir_all(&dir).expect("dir");
    let good = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../mesh-tables/tables/canid8.mesh"
    ))
    .expect("table");
    let mut bad = good.clone();
    bad[1000] ^= 0x40;
    let corrupt = dir.join("corrupt.mesh");
    std::fs::write(&corrupt, &bad).expect("write");
    for (file, expect) in [
        (dir.join("missing.mesh"), "cannot read"),
        (corrupt, "checksum"),
    ] {
        let out = bin()
            .args(["bound", "--steps", "1", "--no-animation", "--mesh"])
            .arg(&file)
            .arg("--out")
            .arg(dir.join("run"))
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{}: {stderr}", file.display());
        assert!(stderr.contains(expect), "{stderr}");
    }
}

#[test]
fn several_faults_apply_together_in_both_directions() {
    // Before, --fault could be given once, in one direction.
    let dir = scratch("faults");
    let out = bin()
        .args([
            "bound",
            "--steps",
            "2",
            "--no-animation",
            "--fault",
            "drop:MotorCommand@100+20:to-drivers",
            "--fault",
            "drop:Imu@300+5",
            "--fault",
            "duplicate:LegSensors@300+4",
            "--out",
        ])
        .arg(&dir)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for line in [
        "MotorCommand ToDrivers from 100 ms for 20 ms: 20 frames touched, 0 added",
        "Imu ToFirmware from 300 ms for 5 ms: 5 frames touched, 0 added",
        "LegSensors ToFirmware from 300 ms for 4 ms: 4 frames touched, 4 added",
    ] {
        assert!(stdout.contains(line), "no '{line}' in\n{stdout}");
    }
    // A message named against its direction is still refused.
    let out = bin()
        .args(["bound", "--fault", "drop:Imu@1+2:to-drivers"])
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("to-firmware"), "{stderr}");
}

#[test]
fn fault_times_are_read_exactly_and_echoed_as_given() {
    // Before, times were read as floats: u64::MAX ms was echoed as
    // 18446744073709552000.
    for (fault, expect) in [
        ("silence@18446744073709551615+1", "'18446744073709551615'"),
        ("silence@1+99999999999999999999", "'99999999999999999999'"),
        ("delay=3600001@1+1", "'3600001'"),
        ("silence@1e3+1", "'1e3'"),
        ("silence@0.0001+1", "'0.0001'"),
    ] {
        let out = bin()
            .args(["bound", "--fault", fault])
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{fault}: {stderr}");
        assert!(stderr.contains(expect), "{fault}: {stderr}");
        assert!(
            !stderr.contains("18446744073709552000"),
            "{fault}: {stderr}"
        );
    }
    let dir = scratch("fault-exact");
    let out = bin()
        .args(["bound", "--steps", "1", "--no-animation"])
        .args(["--fault", "drop:Imu@100.5+2.25", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains("from 100.5 ms for 2.25 ms"), "{stdout}");
}

/// Waits (at most 120 s) until `dir`'s trajectory.csv is over `bytes` long
/// while `child` runs; false if it ended first.
fn wait_for_csv(child: &mut std::process::Child, dir: &std::path::Path, bytes: u64) -> bool {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    loop {
        let size = std::fs::metadata(dir.join("trajectory.csv")).map_or(0, |m| m.len());
        if size > bytes {
            return true;
        }
        if child.try_wait().expect("waits").is_some() || std::time::Instant::now() > deadline {
            return false;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Sends `signal` (a name `kill` knows: INT, TERM, KILL) to `child`.
fn signal(child: &std::process::Child, signal: &str) {
    let status = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(child.id().to_string())
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill -{signal}");
}

#[test]
fn a_second_run_on_the_same_folder_is_refused_while_the_first_runs() {
    // Before, both ran and interleaved their rows and lines in the same
    // files, each exiting 0.
    let dir = scratch("shared-out");
    let mut first = bin()
        .args(["bound", "--steps", "4000", "--no-animation", "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("runs");
    assert!(
        wait_for_csv(&mut first, &dir, 1_000_000),
        "the first run did not start"
    );
    let size = |name: &str| std::fs::metadata(dir.join(name)).map_or(0, |m| m.len());
    let before = size("trajectory.csv");
    let second = bin()
        .args(["bound", "--steps", "2", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("in use by another run"), "{stderr}");
    // The second run touched none of the first run's files.
    assert!(
        size("trajectory.csv") >= before,
        "the second run truncated the CSV"
    );
    assert!(
        first.try_wait().expect("waits").is_none(),
        "the first run stopped"
    );
    // A run that dies leaves no lock: the OS drops it with the process.
    signal(&first, "KILL");
    let _ = first.wait();
    let third = bin()
        .args(["bound", "--steps", "1", "--no-animation", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    assert!(
        third.status.success(),
        "{}",
        String::from_utf8_lossy(&third.stderr)
    );
}

#[test]
fn an_interrupted_run_writes_its_partial_files_and_exits_128_plus_the_signal() {
    // Before, SIGINT and SIGTERM killed the run with no message, leaving
    // 0-byte bound.png and bound.gif.
    for (name, status) in [("INT", 130), ("TERM", 143)] {
        let dir = scratch(&format!("signal-{name}"));
        let mut child = bin()
            .args(["bound", "--steps", "4000", "--out"])
            .arg(&dir)
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("runs");
        assert!(
            wait_for_csv(&mut child, &dir, 1_000_000),
            "SIG{name}: no run"
        );
        signal(&child, name);
        let out = child.wait_with_output().expect("waits");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(status), "SIG{name}: {stdout}");
        assert!(
            stdout.contains(&format!("interrupted by SIG{name}")),
            "SIG{name}: {stdout}"
        );
        // The plot and the animation of the partial run, whole.
        let png = std::fs::read(dir.join("bound.png")).expect("png");
        assert_eq!(&png[1..4], b"PNG", "SIG{name}");
        let (_, delays) = decode_gif(&dir.join("bound.gif"));
        assert!(delays.len() > 10, "SIG{name}: {} frames", delays.len());
        // The CSV ends on a whole row, as far as the run went.
        let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
        assert!(csv.ends_with('\n'), "SIG{name}");
        let end = last_tick_time(&dir);
        assert!(end > 1.0 && end < 999.0, "SIG{name}: ended at {end} s");
    }
}

#[test]
fn a_plant_file_and_settings_over_it_run_and_are_named() {
    let dir = scratch("plant");
    std::fs::create_dir_all(&dir).expect("scratch");
    let file = dir.join("plant.toml");
    std::fs::write(
        &file,
        "latency_ms = 1.0\nseed = 3\n[scale]\nm0 = 1.05\n[noise]\nhip_height = { std = 0.001 }\n",
    )
    .expect("write");
    let out = bin()
        .args(["bound", "--steps", "2", "--no-animation", "--plant"])
        .arg(&file)
        .args(["--plant-set", "command_latency_ms=0.5"])
        .args(["--plant-set", "friction_mu=0.8", "--out"])
        .arg(dir.join("run"))
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find(|l| l.starts_with("plant unlike the firmware's model: "))
        .expect("the plant's line");
    for part in [
        "m0 ",
        "(x1.050)",
        "latency 1 ms",
        "0.5 ms",
        "friction mu 0.8",
        "sensor noise (seed 3)",
    ] {
        assert!(line.contains(part), "{part:?} not in {line}");
    }
    // The floor has the friction limit: the run says how the toes slid.
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("friction: mu = 0.8: ")),
        "{stdout}"
    );
    // The nominal plant says nothing of one.
    let nominal = bin()
        .args(["bound", "--steps", "1", "--no-animation", "--out"])
        .arg(dir.join("nominal"))
        .output()
        .expect("runs");
    assert!(!String::from_utf8_lossy(&nominal.stdout).contains("plant unlike"));
}

#[test]
fn a_plant_file_that_is_not_toml_or_not_there_is_refused() {
    let dir = scratch("bad-plant");
    std::fs::create_dir_all(&dir).expect("scratch");
    let file = dir.join("plant.toml");
    std::fs::write(&file, "latency_ms = = 2\n").expect("write");
    let out = bin()
        .args(["bound", "--plant"])
        .arg(&file)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--plant"), "{stderr}");
    let out = bin()
        .args(["bound", "--plant"])
        .arg(dir.join("missing.toml"))
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("missing.toml"), "{stderr}");
}
