//! The firmware host refuses bad inputs with a message and the documented
//! status, before it opens the CAN interface.

use std::process::Command;

#[test]
fn a_mesh_larger_than_its_budget_is_refused_not_read_for_ever() {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 4000000; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_canid-firmware-host"))
        .args(["--can", "vcan0", "--mesh", "/dev/zero"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    let status = loop {
        if let Some(status) = child.try_wait().expect("waits") {
            break Some(status);
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let out = child.wait_with_output().expect("output");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(status.and_then(|s| s.code()), Some(1), "{stderr}");
    assert!(stderr.contains("budget"), "{stderr}");
}

#[test]
fn bad_arguments_exit_with_status_2() {
    let plan_66 = vec!["u1"; 66].join(",");
    for args in [
        vec!["--can", "vcan0", "--plan", plan_66.as_str()],
        vec!["--can", "vcan0", "--plan", "warp"],
        vec!["--can", "vcan0", "--time-scale", "0"],
        vec!["--plan", "u1"],
        vec!["--can", "vcan0", "--plan", "u1", "--open-loop"],
        vec!["--can", "vcan0", "--plan", "u1", "--mesh", "x.mesh"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_canid-firmware-host"))
            .args(&args)
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    }
}

#[test]
fn it_tells_its_version_and_its_exit_codes() {
    let bin = env!("CARGO_BIN_EXE_canid-firmware-host");
    let out = Command::new(bin).arg("--version").output().expect("runs");
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        concat!("canid-firmware-host ", env!("CARGO_PKG_VERSION"))
    );
    let out = Command::new(bin).arg("--help").output().expect("runs");
    let help = String::from_utf8_lossy(&out.stdout);
    for code in ["0  ", "1  the interface", "2  bad arguments"] {
        assert!(help.contains(code), "no '{code}' in\n{help}");
    }
}
