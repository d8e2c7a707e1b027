//! Host-in-the-loop test helpers. The tests themselves live in `tests/`.

use canid_firmware::FirmwareConfig;
use canid_host_sim::{cycles, ClosedLoop};
use canid_plant::{Model, SimConfig, Terrain};
use canid_shared::{ControllerId, ModelParams};

/// A closed loop on the committed u1 limit cycle, flat ground, 1 kHz.
pub fn u1_closed_loop() -> Result<ClosedLoop, canid_host_sim::SimError> {
    let start = cycles::committed_u1()?;
    Ok(ClosedLoop::new(
        Model::new(ModelParams::CANID),
        Terrain::flat(),
        SimConfig::default(),
        &FirmwareConfig::default(),
        &start,
        ControllerId::PRIMARY,
    ))
}

/// A u1 closed loop (flat ground) whose link carries `fault`, the firmware
/// in-process on the simulated clock with its real-time watchdog timer (as
/// `canid-firmware-host --timing realtime` runs it), deterministic.
pub fn faulty_u1_closed_loop(
    fault: canid_host_sim::faults::Fault,
) -> Result<ClosedLoop, canid_host_sim::SimError> {
    use canid_host_sim::faults::FaultyLink;
    use canid_host_sim::link::{FirmwareClock, InProcess};
    let start = cycles::committed_u1()?;
    let firmware = canid_firmware_host::started_firmware(
        &FirmwareConfig::default(),
        ControllerId::PRIMARY,
        None,
    );
    let link = FaultyLink::new(
        InProcess::with_clock(firmware, FirmwareClock::Simulated),
        fault,
    );
    Ok(ClosedLoop::with_link(
        Model::new(ModelParams::CANID),
        Terrain::flat(),
        SimConfig::default(),
        &start,
        Box::new(link),
    ))
}

/// As [`faulty_u1_closed_loop`], over two gaps (0.15 m wide, 0.8 m and 1.8
/// m ahead of the front toe), the firmware planning across them with the
/// committed table, replanning at the apexes: the terrain messages then
/// carry gaps the run depends on (the robot crosses both in its first 1.1 s).
pub fn faulty_two_gap_closed_loop(
    fault: canid_host_sim::faults::Fault,
) -> Result<ClosedLoop, canid_host_sim::SimError> {
    use canid_firmware::capacity::PlannerCapacity;
    use canid_firmware::{NavigatorPolicy, PlanMode};
    use canid_host_sim::faults::FaultyLink;
    use canid_host_sim::link::{FirmwareClock, InProcess};
    use canid_plant::{model::split, Gap, Leg};
    let start = cycles::committed_u1()?;
    let navigator = canid_firmware_host::navigator_with(
        committed_table()?,
        NavigatorPolicy::default(),
        PlanMode::Replan,
        PlannerCapacity::N16384,
    );
    let firmware = canid_firmware_host::started_firmware(
        &FirmwareConfig::default(),
        ControllerId::PRIMARY,
        Some(navigator),
    );
    let link = FaultyLink::new(
        InProcess::with_clock(firmware, FirmwareClock::Simulated),
        fault,
    );
    let model = Model::new(ModelParams::CANID);
    let front_toe = model.toe_position(Leg::Front, &split(&start.to_state(0.0)).0)[0];
    let terrain = Terrain::with_gaps(
        [0.8, 1.8]
            .iter()
            .map(|x_near| Gap {
                start: front_toe + x_near,
                width: 0.15,
            })
            .collect(),
    );
    Ok(ClosedLoop::with_link(
        model,
        terrain,
        SimConfig::default(),
        &start,
        Box::new(link),
    ))
}

/// The committed mesh table.
pub fn committed_table(
) -> Result<canid_shared::mesh_table::MeshTable<'static>, canid_host_sim::SimError> {
    canid_host_sim::files::load_table(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../mesh-tables/tables/canid8.mesh"
        )
        .as_ref(),
    )
}

/// A u1 closed loop with a gap `x_near` m ahead of the front toe, `width`
/// m wide, and the replanning navigator on the committed table.
pub fn gap_closed_loop(x_near: f64, width: f64) -> Result<ClosedLoop, canid_host_sim::SimError> {
    let mut cl = u1_closed_loop()?;
    let front_toe = cl.sim.model.toe_position(
        canid_plant::Leg::Front,
        &canid_plant::model::split(&cl.sim.state.x).0,
    )[0];
    cl.sim.terrain = Terrain::with_gaps(vec![canid_plant::Gap {
        start: front_toe + x_near,
        width,
    }]);
    Ok(cl.with_navigator(canid_firmware_host::navigator(committed_table()?, false)))
}

/// Where the tests that need a real SocketCAN interface run.
#[derive(Debug, Clone)]
pub struct Vcan {
    /// The interface (e.g. vcan0).
    pub interface: String,
    /// Where `canid-host-sim` and `canid-firmware-host` are.
    pub bin_dir: std::path::PathBuf,
    /// The working directory with `results/` and `mesh-tables/tables/`.
    pub work_dir: std::path::PathBuf,
}

/// The vcan environment, `Ok(None)` when told to skip, or why it cannot run.
///
/// * `CANID_VCAN=IFACE` names the interface (default vcan0); it must open.
/// * `CANID_VCAN_SKIP=1` skips these tests (for a developer machine without
///   CAN: `scripts/test-all` sets it for the native pass and then runs them
///   inside the QEMU guest with `scripts/vm-test`).
/// * `CANID_BIN_DIR` (default `target/release`) and `CANID_WORKDIR`
///   (default the workspace) say where the binaries and data are.
pub fn vcan() -> Result<Option<Vcan>, String> {
    let workspace = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let interface = std::env::var("CANID_VCAN").unwrap_or_else(|_| "vcan0".into());
    use socketcan::Socket as _;
    if let Err(e) = socketcan::CanSocket::open(&interface) {
        if std::env::var("CANID_VCAN_SKIP").is_ok_and(|v| v == "1") {
            eprintln!("SKIPPED (CANID_VCAN_SKIP=1): no CAN interface {interface}: {e}");
            return Ok(None);
        }
        return Err(format!(
            "cannot open CAN interface {interface}: {e}. Create it (modprobe vcan; ip link add dev {interface} type vcan; ip link set up {interface}), or run these tests in the QEMU guest with `bash scripts/vm-test`, or set CANID_VCAN_SKIP=1 to skip them on a developer machine"
        ));
    }
    let bin_dir = std::env::var_os("CANID_BIN_DIR")
        .map(Into::into)
        .unwrap_or_else(|| workspace.join("target/release"));
    for bin in ["canid-host-sim", "canid-firmware-host"] {
        if !bin_dir.join(bin).exists() {
            return Err(format!(
                "{} missing: cargo build --release -p canid-host-sim -p canid-firmware-host (or set CANID_BIN_DIR)",
                bin_dir.join(bin).display()
            ));
        }
    }
    let work_dir = std::env::var_os("CANID_WORKDIR")
        .map(Into::into)
        .unwrap_or(workspace);
    Ok(Some(Vcan {
        interface,
        bin_dir,
        work_dir,
    }))
}
