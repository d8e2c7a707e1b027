//! The primary gait's basin study (`basin`) for the maneuver sequences of
//! exactly N steps (default 4, 4096 sequences, about a minute on two
//! cores): each from the u1 fixed point, then 20 u1 steps, flat ground.
//! Prints how many fell, each one that fell and the step it fell in, and,
//! for the sequences that end with `fl-5`, how many fell with each
//! controller one, two, ... N-1 steps before it: the figures behind the
//! planner's sequence rule (`FL5_AFTER_FL10`).
//!
//!     cargo run --release -p canid-mesh-tables --example basin_sequences -- 4

use canid_firmware::FirmwareConfig;
use canid_mesh_tables::basin::{run, sequences};
use canid_shared::{ControllerId, ControllerSet};
use rayon::prelude::*;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).map_or(Ok(4), |a| a.parse())?;
    let table = canid_host_sim::files::load_table(Path::new("mesh-tables/tables/canid8.mesh"))?;
    let fixed_point =
        canid_host_sim::cycles::load_fixed_point(Path::new("results/limit-cycles.json"), "u1")?;
    let firmware = FirmwareConfig::default();
    let of_length: Vec<Vec<ControllerId>> = sequences(ControllerSet::Extended, n)
        .into_iter()
        .filter(|s| s.len() == n)
        .collect();
    let outcomes: Vec<_> = of_length
        .par_iter()
        .map(|seq| {
            let name = seq.iter().map(|u| u.name()).collect::<Vec<_>>().join(",");
            (
                seq,
                run(&firmware, &table, &fixed_point, &fixed_point, seq, name),
            )
        })
        .collect();
    let fell = outcomes.iter().filter(|(_, o)| !o.stood).count();
    println!("{} sequences of {n} steps, {fell} fell", outcomes.len());
    for (_, o) in outcomes.iter().filter(|(_, o)| !o.stood) {
        println!("  {} fell in step {:?}", o.start, o.fell);
    }
    let fl_minus_5 = ControllerId::new(4)?;
    println!("ending with fl-5, fell / all, with the controller d steps before it:");
    for u in ControllerSet::Extended.ids() {
        let row: Vec<String> = (1..n)
            .map(|d| {
                let with: Vec<_> = outcomes
                    .iter()
                    .filter(|(s, _)| s[n - 1] == fl_minus_5 && s[n - 1 - d] == u)
                    .collect();
                let fell = with.iter().filter(|(_, o)| !o.stood).count();
                format!("d={d}: {fell}/{}", with.len())
            })
            .collect();
        println!("  {:6} {}", u.name(), row.join("  "));
    }
    Ok(())
}
