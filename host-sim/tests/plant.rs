//! The plant (the model, its equations and integrators, the hybrid
//! simulation, the apex section and the ground) depends on `canid_shared`
//! alone, never on the firmware it runs against: closing the loop is the
//! job of `closed_loop` and the modules around it.

/// Each plant module of `host-sim/src`, with its source.
const PLANT: [(&str, &str); 7] = [
    ("simulation.rs", include_str!("../src/simulation.rs")),
    ("model.rs", include_str!("../src/model.rs")),
    ("equations.rs", include_str!("../src/equations.rs")),
    ("integrator.rs", include_str!("../src/integrator.rs")),
    ("rosenbrock.rs", include_str!("../src/rosenbrock.rs")),
    ("apex.rs", include_str!("../src/apex.rs")),
    ("terrain.rs", include_str!("../src/terrain.rs")),
];

#[test]
fn the_plant_modules_name_no_firmware_item() {
    for (file, source) in PLANT {
        assert!(
            !source.contains("canid_firmware"),
            "host-sim/src/{file} uses canid_firmware: the plant takes what it shares with the firmware from canid_shared"
        );
    }
}
