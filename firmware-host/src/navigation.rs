//! The boxed navigator the simulator and the firmware host process both
//! put into the firmware, and the firmware as every host run starts it.

use canid_firmware::capacity::{PlannerCapacity, HOST_PLANNER_NODES};
use canid_firmware::navigator::{
    ApexObservation, ApexPlanner, Found, Navigator, NavigatorPolicy, NavigatorStats, PlanMode,
};
use canid_firmware::planner::{GapTask, NoPlan, Planner};
use canid_firmware::schedule::ControllerSchedule;
use canid_firmware::{Firmware, FirmwareConfig, FirmwareError};
use canid_shared::mesh_table::MeshTable;
use canid_shared::ControllerId;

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
