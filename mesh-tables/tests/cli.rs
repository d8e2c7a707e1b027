//! The offline tools refuse bad arguments with status 2 (clap's usage
//! error), before any work; `sweep --animate` writes a case's animation,
//! the same bytes every time.

use std::process::Command;

#[test]
fn bad_arguments_exit_with_status_2() {
    for args in [
        ["mesh", "--dthr", "0"],
        ["mesh", "--dthr", "NaN"],
        ["mesh", "--dthr", "inf"],
        ["mesh", "--dthr", "-1"],
        ["sweep", "--step", "0"],
        ["sweep", "--step", "nan"],
        ["limit-cycle", "--tolerance", "2"],
        ["mesh", "--model", "5dof"],
        ["sweep", "--width-step", "0"],
        ["sweep", "--dthr", "-1"],
        // Commands only the 4-DOF model has refuse the 8-DOF one.
        ["controllers", "--model", "8dof"],
        ["nominal-sample", "--model", "8dof"],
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
        (
            vec![
                "mesh",
                "--model",
                "4dof",
                "--feedback-effort",
                "1",
                "--out",
                "x",
            ],
            "8-DOF",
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
