//! Reading the limit cycles that `canid-mesh-tables limit-cycle` writes
//! (`results/limit-cycles.json`).

use crate::SimError;
use canid_firmware_host::read_bounded;
use canid_plant::apex::check_start;
use canid_plant::{ApexState, Model, SimConfig};
use canid_shared::{ControllerId, ModelParams};
use serde::Deserialize;
use std::path::Path;

/// The fields of one limit-cycle record that the simulator needs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CycleRecord {
    /// Controller name.
    pub name: String,
    /// The controller's u = [th_rl_TD, th_fl_TD, th_f], deg.
    pub u_deg: [f64; 3],
    /// Whether Newton converged.
    pub converged: bool,
    /// Whether the cycle is stable (every |eigenvalue| of dP/dx below 1).
    pub stable: bool,
    /// The apex fixed point.
    pub fixed_point: ApexState,
}

/// How far a record's `u_deg` may be from its controller's, deg (they are
/// written from the same f32 values).
const U_TOLERANCE_DEG: f64 = 1e-4;

/// The largest limit-cycle file read, bytes (the committed one is 7 KB).
pub const BUDGET_BYTES: usize = 1 << 20;

/// The committed limit-cycle file, relative to the workspace root.
pub const DEFAULT_PATH: &str = "results/limit-cycles.json";

/// The converged, stable fixed point of controller `name` in the file at
/// `path`: refused, with the reason, unless the record is of that
/// controller's u and its state is one a run can start from
/// ([`check_start`]: finite, in range, above the ground).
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
    if !record.converged {
        return Err(format(format!("the {name} limit cycle did not converge")));
    }
    if !record.stable {
        return Err(format(format!(
            "the {name} limit cycle is not stable: no start for a run"
        )));
    }
    if let Ok(id) = ControllerId::from_name(name) {
        let u = id.controller().as_degrees().map(f64::from);
        let off = record
            .u_deg
            .iter()
            .zip(u)
            .any(|(a, b)| (a - b).abs().is_nan() || (a - b).abs() > U_TOLERANCE_DEG);
        if off {
            return Err(format(format!(
                "the {name} record is for u = {:?} deg, but {name} is {u:?} deg",
                record.u_deg
            )));
        }
    }
    let model = Model::new(ModelParams::CANID);
    check_start(
        &model,
        SimConfig::default().pitch_limit,
        &record.fixed_point,
    )
    .map_err(|e| {
        format(format!(
            "the {name} fixed point is no physical start state: {e}"
        ))
    })?;
    Ok(record.fixed_point)
}

/// The u1 fixed point from the committed file (for tests and benchmarks).
pub fn committed_u1() -> Result<ApexState, SimError> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(DEFAULT_PATH);
    load_fixed_point(&root, "u1")
}
