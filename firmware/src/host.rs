//! Host-side helpers (with the `std` feature): the boxed navigator the
//! simulator and the firmware host process both put into the firmware.

use crate::capacity::{PlannerCapacity, HOST_PLANNER_NODES};
use crate::navigator::{
    ApexObservation, ApexPlanner, Found, Navigator, NavigatorPolicy, NavigatorStats, PlanMode,
};
use crate::planner::{GapTask, NoPlan, Planner};
use crate::schedule::ControllerSchedule;
use crate::{Firmware, FirmwareConfig, FirmwareError};
use canid_shared::mesh_table::{MeshTable, MAX_TABLE_BYTES};
use canid_shared::{ControllerId, SharedError};
use std::boxed::Box;
use std::vec::Vec;

/// A navigator of any planner capacity, as a host holds it.
pub trait HostNavigation: ApexPlanner + Send {
    /// The navigator's counters.
    fn stats(&self) -> NavigatorStats;
    /// The mesh table.
    fn table(&self) -> &MeshTable<'static>;
    /// Search nodes its planner has room for.
    fn capacity(&self) -> usize;
}

impl<const N: usize> HostNavigation for Navigator<'static, N> {
    fn stats(&self) -> NavigatorStats {
        self.stats
    }

    fn table(&self) -> &MeshTable<'static> {
        Navigator::table(self)
    }

    fn capacity(&self) -> usize {
        N
    }
}

/// The navigator a host runs inside the firmware (search room for
/// [`HOST_PLANNER_NODES`] unless made by [`navigator_with`]).
pub type HostNavigator = dyn HostNavigation;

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
                "HostPlanner({} nodes, room for {}, {:?})",
                n.table().node_count(),
                n.capacity(),
                n.stats()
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

/// The navigator over `table`: replanning at the apexes, or planning once
/// per gap (`open_loop`, the paper's way), with the host's planner
/// capacity.
pub fn navigator(table: MeshTable<'static>, open_loop: bool) -> Box<HostNavigator> {
    Box::new(Navigator::<HOST_PLANNER_NODES>::new(
        table,
        NavigatorPolicy::default(),
        plan_mode(open_loop),
    ))
}

/// Replanning, or open loop.
pub fn plan_mode(open_loop: bool) -> PlanMode {
    if open_loop {
        PlanMode::OpenLoop
    } else {
        PlanMode::Replan
    }
}

/// Runs `$f::<N>($args)` for the planner capacity `$capacity`.
macro_rules! with_capacity {
    ($capacity:expr, $f:ident($($arg:expr),*)) => {
        match $capacity {
            PlannerCapacity::N256 => $f::<256>($($arg),*),
            PlannerCapacity::N512 => $f::<512>($($arg),*),
            PlannerCapacity::N1024 => $f::<1024>($($arg),*),
            PlannerCapacity::N2048 => $f::<2048>($($arg),*),
            PlannerCapacity::N4096 => $f::<4096>($($arg),*),
            PlannerCapacity::N8192 => $f::<8192>($($arg),*),
            PlannerCapacity::N16384 => $f::<16384>($($arg),*),
        }
    };
}

fn boxed_navigator<const N: usize>(
    table: MeshTable<'static>,
    policy: NavigatorPolicy,
    mode: PlanMode,
) -> Box<HostNavigator> {
    Box::new(Navigator::<N>::new(table, policy, mode))
}

/// A navigator with `policy` whose planner has `capacity`: the board's
/// planner can be run on a host.
pub fn navigator_with(
    table: MeshTable<'static>,
    policy: NavigatorPolicy,
    mode: PlanMode,
    capacity: PlannerCapacity,
) -> Box<HostNavigator> {
    with_capacity!(capacity, boxed_navigator(table, policy, mode))
}

fn plan_once<const N: usize>(
    table: &MeshTable<'_>,
    start: usize,
    gap: &GapTask,
    policy: &NavigatorPolicy,
) -> Result<Found, NoPlan> {
    let mut planner: Box<Planner<N>> = Box::default();
    policy.search(&mut planner, table, start, gap)
}

/// The search a navigator with `policy` makes (its rules, then its
/// fallback's, then the first gap alone: [`NavigatorPolicy::search`]) by a
/// planner of `capacity`.
pub fn plan_with(
    capacity: PlannerCapacity,
    table: &MeshTable<'_>,
    start: usize,
    gap: &GapTask,
    policy: &NavigatorPolicy,
) -> Result<Found, NoPlan> {
    with_capacity!(capacity, plan_once(table, start, gap, policy))
}

/// A planner capacity from a command line (search nodes, one of
/// [`PLANNER_CAPACITIES`](crate::capacity::PLANNER_CAPACITIES)).
pub fn parse_planner_nodes(s: &str) -> Result<PlannerCapacity, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}': not a number"))?;
    PlannerCapacity::from_nodes(n).map_err(|e| e.to_string())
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
