//! The offline tools refuse bad arguments with status 2 (clap's usage
//! error), before any work.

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
