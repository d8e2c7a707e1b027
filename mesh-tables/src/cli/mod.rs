//! The commands of `canid-mesh-tables`, one module each, and what they
//! share: writing results, checking outputs before the work, progress bars.

pub mod arguments;
pub mod basin;
pub mod four_dof;
pub mod limit_cycle;
pub mod mesh;
pub mod reach;
pub mod robustness;
pub mod sweep;

use canid_firmware::FirmwareConfig;
use canid_mesh_tables::MeshToolError;
use canid_shared::ControllerSet;
use std::path::Path;

/// Writes `value` as pretty JSON (and a final newline) to `out`, making its
/// directory if needed.
pub fn write_json(out: &Path, value: &impl serde::Serialize) -> Result<(), MeshToolError> {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dir_all(dir)?;
    }
    let json = serde_json::to_string_pretty(value)?;
    write(out, json + "\n")
}

/// Creates `dir` and its parents.
pub fn create_dir_all(dir: &Path) -> Result<(), MeshToolError> {
    std::fs::create_dir_all(dir).map_err(|source| MeshToolError::Write {
        path: dir.into(),
        source,
    })
}

/// Writes `bytes` to `path`.
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), MeshToolError> {
    std::fs::write(path, bytes).map_err(|source| MeshToolError::Write {
        path: path.into(),
        source,
    })
}

/// Checks, before a long computation, that `out` can be written: makes its
/// folder, then opens the file for writing without changing it (a file
/// that was not there is created and removed again), so that a command
/// given an output it cannot write fails at once, not after the work.
pub fn check_output_file(out: &Path) -> Result<(), MeshToolError> {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dir_all(dir)?;
    }
    let error = |source| MeshToolError::Write {
        path: out.into(),
        source,
    };
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(out)
    {
        Ok(file) => {
            drop(file);
            std::fs::remove_file(out).map_err(error)
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => std::fs::OpenOptions::new()
            .write(true)
            .open(out)
            .map(drop)
            .map_err(error),
        Err(e) => Err(error(e)),
    }
}

/// [`check_output_file`] for the files `names` in the output folder `dir`,
/// which it makes.
pub fn check_output_dir(dir: &Path, names: &[&str]) -> Result<(), MeshToolError> {
    create_dir_all(dir)?;
    names
        .iter()
        .try_for_each(|name| check_output_file(&dir.join(name)))
}

/// A progress bar on stderr of `len` steps, `unit` after the count (no
/// bar when stderr is not a terminal: indicatif draws to a terminal only,
/// so logs and the outputs stay as they were).
pub fn progress_bar(len: u64, unit: &str) -> Result<indicatif::ProgressBar, MeshToolError> {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit}{{msg}}"
        ))
        .map_err(|e| MeshToolError::Progress(e.to_string()))?,
    );
    Ok(bar)
}

/// A mesh's progress ([`canid_mesh_tables::mesh::Progress`]) on a
/// [`progress_bar`]: the simulated steps so far and the nodes.
pub struct Bar(pub indicatif::ProgressBar);

impl canid_mesh_tables::mesh::Progress for Bar {
    fn update(&self, done: u64, total: u64, nodes: usize) {
        self.0.set_length(total);
        self.0.set_position(done);
        self.0.set_message(format!(", {nodes} nodes"));
    }
}

/// The apex feedback's correction limit in `mesh` and `sweep`, deg (the
/// default of `basin --limit-deg`).
pub const FEEDBACK_LIMIT_DEG: f32 = 5.0;

/// The firmware under the apex feedback of `effort` and `limit` (deg) at
/// the u1 fixed point `seed`, and its design, said on the terminal.
pub fn feedback_firmware(
    seed: &canid_plant::ApexState,
    effort: f64,
    limit: f32,
) -> Result<(FirmwareConfig, canid_mesh_tables::apex_feedback::Design), MeshToolError> {
    let (firmware, design) =
        canid_mesh_tables::apex_feedback::firmware_with_feedback(seed, effort, limit)
            .map_err(MeshToolError::FeedbackDesign)?;
    let top = |v: &[f64]| {
        v.iter()
            .take(3)
            .map(|l| format!("{l:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    canid_host_sim::say!(
        "apex feedback (LQR, effort {effort} per deg^2, limit {limit} deg): largest |eigenvalues| {} on u1 alone, {} under the feedback",
        top(&design.open_loop_eigenvalue_abs),
        top(&design.closed_loop_eigenvalue_abs)
    );
    Ok((firmware, design))
}

/// A set's controllers by name, space separated (`u1 rl+5 ...`).
pub fn controller_names(set: ControllerSet) -> String {
    set.ids().map(|u| u.name()).collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checking_an_output_leaves_no_file_and_keeps_an_existing_one() {
        let dir = std::env::temp_dir().join(format!("canid-check-output-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let new = dir.join("a/b/new.json");
        check_output_file(&new).expect("writable");
        assert!(new.parent().is_some_and(Path::is_dir), "its folder made");
        assert!(!new.exists(), "no file left behind");
        let old = dir.join("old.json");
        std::fs::write(&old, b"kept").expect("written");
        check_output_file(&old).expect("writable");
        assert_eq!(std::fs::read(&old).expect("read"), b"kept");
        check_output_dir(&dir.join("c"), &["sweep.json"]).expect("writable");
        assert!(dir.join("c").is_dir() && !dir.join("c/sweep.json").exists());
        let e = check_output_file(&dir).expect_err("a folder is not a file");
        assert!(e.to_string().contains(&dir.display().to_string()), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
