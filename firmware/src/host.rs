//! Host-side helpers (with the `std` feature): the boxed navigator the
//! simulator and the firmware host process both put into the firmware.

use crate::navigator::{ApexObservation, ApexPlanner, Navigator, PlanMode};
use crate::planner::PlannerConfig;
use crate::schedule::ControllerSchedule;
use crate::{Firmware, FirmwareConfig, FirmwareError};
use canid_shared::mesh_table::{MeshTable, MAX_TABLE_BYTES};
use canid_shared::{ControllerId, SharedError};
use std::boxed::Box;
use std::vec::Vec;

/// The navigator a host runs inside the firmware (search room for 16384 nodes).
pub type HostNavigator = Navigator<'static, 16384>;

/// The firmware's planner on a host: a boxed navigator, or none.
#[derive(Default)]
pub struct HostPlanner(pub Option<Box<HostNavigator>>);

impl ApexPlanner for HostPlanner {
    fn at_apex(
        &mut self,
        observation: &ApexObservation,
        schedule: &mut ControllerSchedule,
    ) -> bool {
        match self.0.as_deref_mut() {
            Some(n) => n.at_apex(observation, schedule),
            None => false,
        }
    }
}

impl core::fmt::Debug for HostPlanner {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match &self.0 {
            Some(n) => write!(
                f,
                "HostPlanner({} nodes, {:?})",
                n.table().node_count(),
                n.stats
            ),
            None => write!(f, "HostPlanner(none)"),
        }
    }
}

/// Reads the file at `path`, refusing one longer than `budget` bytes
/// (`ErrorKind::FileTooLarge`) after reading at most one byte past it: an
/// input file is never read beyond its budget, whatever it is (a device
/// such as /dev/zero, a huge file).
pub fn read_bounded(path: &std::path::Path, budget: usize) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(budget as u64 + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() > budget {
        return Err(std::io::Error::new(
            std::io::ErrorKind::FileTooLarge,
            format!("larger than its budget of {budget} bytes"),
        ));
    }
    Ok(bytes)
}

/// Reads a mesh table file, no longer than the longest valid table
/// ([`MAX_TABLE_BYTES`]).
pub fn read_table_file(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    read_bounded(path, MAX_TABLE_BYTES)
}

/// Parses a mesh table kept for the rest of the process (a host loads one
/// table and keeps it, as a board keeps it in flash).
pub fn keep_table(bytes: Vec<u8>) -> Result<MeshTable<'static>, SharedError> {
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    MeshTable::parse(bytes)
}

/// The navigator over `table`: replanning at every apex, or planning once
/// per gap (`open_loop`, the paper's way).
pub fn navigator(table: MeshTable<'static>, open_loop: bool) -> Box<HostNavigator> {
    let mode = if open_loop {
        PlanMode::OpenLoop
    } else {
        PlanMode::Replan
    };
    Box::new(Navigator::new(table, PlannerConfig::default(), mode))
}

/// A host firmware at a flight apex with `first` for the step that begins,
/// and the navigator if one is given.
pub fn started_firmware(
    config: &FirmwareConfig,
    first: ControllerId,
    navigator: Option<Box<HostNavigator>>,
) -> Firmware<HostPlanner> {
    let mut firmware = Firmware::with_planner(config, HostPlanner(navigator));
    firmware.start_at_apex(first);
    firmware
}

/// The firmware as every host run starts it: at a flight apex, running
/// `plan` in the first steps (u1 when empty, and after it), with the
/// navigator if one is given. The simulator's in-process firmware and the
/// firmware host process are both made here, so they start the same.
pub fn configured_firmware(
    config: &FirmwareConfig,
    plan: &[ControllerId],
    navigator: Option<Box<HostNavigator>>,
) -> Result<Firmware<HostPlanner>, FirmwareError> {
    let first = plan.first().copied().unwrap_or(ControllerId::PRIMARY);
    let mut firmware = started_firmware(config, first, navigator);
    if plan.len() > 1 {
        firmware.schedule_mut().set(&plan[1..])?;
    }
    Ok(firmware)
}

/// A controller name from a command line (`u1`, `rl+5`, ...), for the
/// host programs' argument parsers.
pub fn parse_controller(s: &str) -> Result<ControllerId, String> {
    ControllerId::from_name(s.trim()).map_err(|e| format!("'{s}': {e}"))
}

/// A real-time slow-down factor from a command line (0 < S <= 1), shared by
/// the simulator and the firmware host process, which must agree on it.
pub fn parse_time_scale(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}': not a number"))?;
    if v.is_finite() && v > 0.0 && v <= 1.0 {
        Ok(v)
    } else {
        Err(format!("{v}: the time scale must be above 0 and at most 1"))
    }
}
