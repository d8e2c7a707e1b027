//! The offline tools' command line: bad arguments refused with status 2
//! (clap's usage error) and an unwritable output with status 1, both before
//! any work; the 4-DOF commands under `four-dof`; `--version` and the exit
//! statuses in `--help`; the committed inputs read from any folder; `sweep
//! --animate` writes a case's animation, the same bytes every time;
//! `robustness` writes the same bytes every time and names a bad
//! distribution's key.

use std::process::Command;

#[test]
fn bad_arguments_exit_with_status_2() {
    for args in [
        &["mesh", "--dthr", "0"][..],
        &["mesh", "--dthr", "NaN"],
        &["mesh", "--dthr", "inf"],
        &["mesh", "--dthr", "-1"],
        &["mesh", "--max-nodes", "0"],
        &["sweep", "--step", "0"],
        &["sweep", "--step", "nan"],
        &["limit-cycle", "--tolerance", "2"],
        &["four-dof", "sweep", "--width-step", "0"],
        &["four-dof", "sweep", "--dthr", "-1"],
        &["four-dof", "mesh", "--max-nodes", "0"],
        &["four-dof", "controllers", "--continuation-cm", "6"],
        &["four-dof", "controllers", "--continuation-cm", "NaN"],
        &["four-dof", "basin"],
        &["robustness", "--draws", "0"],
        &["robustness", "--seed", "-1"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(args)
            .current_dir(std::env::temp_dir())
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("error"), "{args:?}: {stderr}");
    }
}

/// The model is the command tree's, not an option: the 4-DOF commands
/// live under `four-dof`, and an option of the other model's form of a
/// command is a usage error there (clap's, before any work).
#[test]
fn each_model_s_commands_take_only_their_options() {
    for args in [
        &["mesh", "--model", "4dof"][..],
        &["mesh", "--model", "8dof"],
        &["sweep", "--model", "4dof"],
        &["mesh", "--controllers", "results/4dof/controllers.json"],
        &["sweep", "--width-step", "0.02"],
        &["sweep", "--eight-dof-sweep", "x.json"],
        &["controllers"],
        &["nominal-sample"],
        &["four-dof", "mesh", "--samples", "8"],
        &["four-dof", "mesh", "--controller-set", "paper"],
        &["four-dof", "mesh", "--feedback-effort", "1", "--out", "x"],
        &["four-dof", "sweep", "--mesh", "x.mesh"],
        &["four-dof", "sweep", "--paper-planner"],
        &["four-dof", "sweep", "--feedback-effort", "1", "--out", "x"],
        &["four-dof", "controllers", "--model", "4dof"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(args)
            .current_dir(std::env::temp_dir())
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("unexpected argument") || stderr.contains("unrecognized subcommand"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn four_dof_lists_its_commands_and_their_options() {
    let help = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(args)
            .output()
            .expect("runs");
        assert!(out.status.success(), "{args:?}");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let group = help(&["four-dof", "--help"]);
    for command in ["controllers", "nominal-sample", "mesh", "sweep"] {
        assert!(group.contains(&format!("  {command} ")), "{group}");
    }
    let mesh = help(&["four-dof", "mesh", "--help"]);
    for option in ["--dthr", "--max-nodes", "--controllers", "--out"] {
        assert!(mesh.contains(option), "{mesh}");
    }
    for option in [
        "--model",
        "--samples",
        "--limit-cycles",
        "--feedback-effort",
    ] {
        assert!(!mesh.contains(option), "{mesh}");
    }
    let sweep = help(&["four-dof", "sweep", "--help"]);
    for option in ["--width-step", "--eight-dof-sweep", "--controllers"] {
        assert!(sweep.contains(option), "{sweep}");
    }
    assert!(!sweep.contains("--paper-planner"), "{sweep}");
    let top = help(&["--help"]);
    assert!(top.contains("four-dof"), "{top}");
    assert!(!top.contains("nominal-sample"), "{top}");
}

#[test]
fn bad_animate_arguments_exit_with_status_2_and_say_why() {
    for (args, expect) in [
        (vec!["sweep", "--animate", "1.0"], "X_NEAR:WIDTH"),
        (vec!["sweep", "--animate", "x:0.3"], "not a number"),
        (vec!["sweep", "--animate", "1.0:0"], "WIDTH"),
        (
            vec!["sweep", "--animate", "1.0:0.3", "--animation-speed", "0"],
            "animation speed",
        ),
        (
            vec!["sweep", "--animate", "1.0:0.3", "--animation-speed", "-2"],
            "animation speed",
        ),
        (vec!["sweep", "--animation-dir", "x"], "--animate"),
        (vec!["sweep", "--animation-speed", "0.5"], "--animate"),
        (vec!["sweep", "--feedback-effort", "0"], "above 0"),
        (vec!["sweep", "--feedback-effort", "NaN"], "above 0"),
        (
            vec!["mesh", "--feedback-effort=-1", "--out", "x"],
            "above 0",
        ),
        (vec!["mesh", "--feedback-effort", "x"], "not a number"),
        (vec!["mesh", "--feedback-effort", "1"], "--out"),
        (
            vec!["sweep", "--feedback-effort", "1", "--out", "x"],
            "--mesh",
        ),
        (vec!["basin", "--effort", "2"], "--feedback"),
        (
            vec!["sweep", "--feedback-effort", "1", "--animate", "1.0:0.3"],
            "--animate",
        ),
        (vec!["basin", "--effort", "0"], "above 0"),
        (vec!["basin", "--limit-deg", "45"], "at most 30"),
        (vec!["basin", "--limit-deg", "inf"], "at most 30"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(&args)
            .current_dir(std::env::temp_dir())
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
    }
}

#[test]
fn sweep_animate_writes_a_case_s_runs_the_same_bytes_every_time() {
    let root = std::env::temp_dir().join(format!("canid-sweep-animate-{}", std::process::id()));
    let mut files = Vec::new();
    for run in ["a", "b"] {
        let dir = root.join(run);
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(["sweep", "--animate", "0.3:0.1", "--animation-speed", "0.5"])
            .arg("--animation-dir")
            .arg(&dir)
            .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
            .output()
            .expect("runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let path = dir.join("gap-0.3-0.1-replan.gif");
        assert!(stdout.contains("gap-0.3-0.1-replan.gif"), "{stdout}");
        // The frames the output names, each decoded by the gif crate.
        let mut delays = Vec::new();
        let size = canid_host_sim::gif_writer::read_gif(&path, |_, d, _| delays.push(d))
            .expect("a GIF that decodes");
        assert_eq!(size, (800, 300));
        assert!(
            stdout.contains(&format!("({} frames,", delays.len())),
            "{stdout}"
        );
        files.push(std::fs::read(&path).expect("written"));
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(files[0] == files[1], "two runs wrote different bytes");
}

#[test]
fn version_and_exit_statuses_are_in_the_help() {
    let run = |arg: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .arg(arg)
            .output()
            .expect("runs");
        assert!(out.status.success(), "{arg}");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    assert_eq!(
        run("--version").trim(),
        concat!("canid-mesh-tables ", env!("CARGO_PKG_VERSION"))
    );
    let help = run("--help");
    let statuses = &help[help.find("Exit status:").expect("an exit status section")..];
    for status in ["0 ", "1 ", "2 ", "141 "] {
        assert!(
            statuses.lines().any(|l| l.trim_start().starts_with(status)),
            "{status}: {statuses}"
        );
    }
}

/// A scratch folder of this test process, removed when dropped.
struct Scratch(std::path::PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The default inputs are the committed files of the workspace, wherever
/// the tool is started; the outputs stay relative to the current folder.
#[test]
fn default_inputs_are_read_from_any_folder() {
    let dir = std::env::temp_dir().join(format!("canid-cli-defaults-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    let scratch = Scratch(dir);
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(args)
            .current_dir(&scratch.0)
            .env_remove("CANID_DATA_DIR")
            .output()
            .expect("runs");
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "{args:?}: {stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        stdout
    };
    // The default limit cycles.
    let reach = run(&["reach", "--gap", "1.0:0.1", "--depth", "1"]);
    assert!(reach.contains("crossing sequences"), "{reach}");
    // The default mesh table and limit cycles; the output in this folder.
    let sweep = run(&["sweep", "--step", "0.7", "--out", "sweep"]);
    assert!(sweep.contains("table nodes"), "{sweep}");
    assert!(scratch.0.join("sweep/sweep.json").is_file());
}

/// A long command given an output it cannot write says so at once, not
/// after minutes of work.
#[test]
fn unwritable_outputs_fail_at_once_with_status_1() {
    for (args, path) in [
        (&["mesh", "--out", "/proc/x.mesh"][..], "/proc/x.mesh"),
        (&["sweep", "--out", "/proc/x"], "/proc/x"),
        (&["sweep", "--off-grid", "3", "--out", "/proc/x"], "/proc/x"),
        (&["basin", "--out", "/proc/x.json"], "/proc/x.json"),
        (&["limit-cycle", "--out", "/proc/x.json"], "/proc/x.json"),
        (
            &["four-dof", "controllers", "--out", "/proc/x.json"],
            "/proc/x.json",
        ),
        (
            &["four-dof", "nominal-sample", "--out", "/proc/x.json"],
            "/proc/x.json",
        ),
        (
            &["four-dof", "mesh", "--out", "/proc/x.json"],
            "/proc/x.json",
        ),
        (&["four-dof", "sweep", "--out", "/proc/x"], "/proc/x"),
        (&["robustness", "--out", "/proc/x"], "/proc/x"),
    ] {
        let start = std::time::Instant::now();
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(args)
            .current_dir(std::env::temp_dir())
            .output()
            .expect("runs");
        let elapsed = start.elapsed();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains(&format!("cannot write {path}")),
            "{args:?}: {stderr}"
        );
        assert!(elapsed.as_secs_f64() < 1.0, "{args:?}: {elapsed:?}");
    }
}

/// The Monte Carlo writes every draw, the same bytes from the same seed.
#[test]
fn robustness_writes_every_draw_the_same_bytes_every_time() {
    let root = std::env::temp_dir().join(format!("canid-robustness-{}", std::process::id()));
    let scratch = Scratch(root.clone());
    let mut files = Vec::new();
    for run in ["a", "b"] {
        let dir = scratch.0.join(run);
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(["robustness", "--distribution", "harsh", "--draws", "3"])
            .arg("--out")
            .arg(&dir)
            .output()
            .expect("runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains("harsh plants, 3 draws"), "{stdout}");
        assert!(dir.join("robustness.png").is_file());
        files.push(std::fs::read(dir.join("robustness.json")).expect("written"));
    }
    assert!(files[0] == files[1], "two runs wrote different bytes");
    let json: serde_json::Value = serde_json::from_slice(&files[0]).expect("JSON");
    let draws = json["draws"].as_array().expect("draws");
    assert_eq!(draws.len(), 3);
    let crossed = draws
        .iter()
        .filter(|d| d["replan"]["success"] == true)
        .count();
    assert_eq!(json["summary"]["replan"]["crossed"], crossed);
    for d in draws {
        let latency = d["plant"]["latency_ms"].as_f64().expect("a latency");
        assert!((0.0..=4.0).contains(&latency), "{d}");
        // A run that did not cross says why.
        assert!(d["replan"]["success"] == true || d["replan"]["failure"].is_string());
    }
}

/// A distribution file with a bad key, or one that is not there, is
/// refused with status 1 and the reason, before any work.
#[test]
fn a_bad_distribution_is_refused_naming_it() {
    let root = std::env::temp_dir().join(format!("canid-distribution-{}", std::process::id()));
    std::fs::create_dir_all(&root).expect("a scratch folder");
    let scratch = Scratch(root);
    let file = scratch.0.join("lab.toml");
    std::fs::write(&file, "latency_ms = [0, 1]\nlatency = 2\n").expect("written");
    let missing = scratch.0.join("missing.toml");
    for (distribution, says) in [
        (file.to_str().expect("UTF-8"), "latency:"),
        (
            missing.to_str().expect("UTF-8"),
            "neither realistic, harsh nor a readable file",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_canid-mesh-tables"))
            .args(["robustness", "--distribution", distribution, "--out"])
            .arg(scratch.0.join("out"))
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{distribution}: {stderr}");
        assert!(stderr.contains(says), "{distribution}: {stderr}");
    }
}
