//! Reading the limit cycles that `canid-mesh-tables limit-cycle` writes
//! (`results/limit-cycles.json`).

use crate::SimError;
use canid_firmware_host::read_bounded;
use canid_plant::ApexState;
use serde::Deserialize;
use std::path::Path;

/// The fields of one limit-cycle record that the simulator needs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CycleRecord {
    /// Controller name.
    pub name: String,
    /// Whether Newton converged.
    pub converged: bool,
    /// The apex fixed point.
    pub fixed_point: ApexState,
}

/// The largest limit-cycle file read, bytes (the committed one is 7 KB).
pub const BUDGET_BYTES: usize = 1 << 20;

/// The committed limit-cycle file, relative to the workspace root.
pub const DEFAULT_PATH: &str = "results/limit-cycles.json";

/// The converged fixed point of controller `name` in the file at `path`.
pub fn load_fixed_point(path: &Path, name: &str) -> Result<ApexState, SimError> {
    let bytes = read_bounded(path, BUDGET_BYTES).map_err(|source| SimError::Read {
        path: path.into(),
        source,
        hint: "run `cargo run --release -p canid-mesh-tables -- limit-cycle` to make it",
    })?;
    let text = String::from_utf8(bytes).map_err(|_| SimError::Format {
        path: path.into(),
        message: "not a limit-cycle file: not UTF-8 text".into(),
    })?;
    let format = |message: String| SimError::Format {
        path: path.into(),
        message,
    };
    let records: Vec<CycleRecord> =
        serde_json::from_str(&text).map_err(|e| format(format!("not a limit-cycle file: {e}")))?;
    let record = records
        .into_iter()
        .find(|r| r.name == name)
        .ok_or_else(|| format(format!("no limit cycle for controller {name}")))?;
    if !record.converged || !record.fixed_point.is_finite() {
        return Err(format(format!("the {name} limit cycle did not converge")));
    }
    Ok(record.fixed_point)
}

/// The u1 fixed point from the committed file (for tests and benchmarks).
pub fn committed_u1() -> Result<ApexState, SimError> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(DEFAULT_PATH);
    load_fixed_point(&root, "u1")
}
