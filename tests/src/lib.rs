//! Host-in-the-loop test helpers. The tests themselves live in `tests/`.

use canid_firmware::FirmwareConfig;
use canid_host_sim::{cycles, ClosedLoop, Model, SimConfig, Terrain};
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
        1000.0,
    ))
}
