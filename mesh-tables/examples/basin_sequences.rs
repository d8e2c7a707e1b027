//! The primary gait's basin study (`basin`) for the maneuver sequences of
//! two to N steps (default 4: 64 + 512 + 4096 sequences, about a minute
//! on two cores): each from the u1 fixed point, then 20 u1 steps, flat
//! ground. Prints, for N steps, how many fell and each one that fell; for
//! the sequences of N steps that end with `fl-5`, how many fell with each
//! controller one, two, ... N-1 steps before it (the figures behind the
//! planner's `FL5_AFTER_FL10`); and the falling sequences with no shorter
//! falling one among their first or last steps, as the planner's
//! `BASIN_FALLS` lists them.
//!
//!     cargo run --release -p canid-mesh-tables --example basin_sequences -- 4

use canid_firmware::FirmwareConfig;
use canid_mesh_tables::basin::{run, sequences};
use canid_shared::{ControllerId, ControllerSet};
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).map_or(Ok(4), |a| a.parse())?;
    let table = canid_host_sim::files::load_table(Path::new("mesh-tables/tables/canid8.mesh"))?;
    let fixed_point =
        canid_host_sim::cycles::load_fixed_point(Path::new("results/limit-cycles.json"), "u1")?;
    let firmware = FirmwareConfig::default();
    let all: Vec<Vec<ControllerId>> = sequences(ControllerSet::Extended, n)
        .into_iter()
        .filter(|s| s.len() >= 2)
        .collect();
    let outcomes: Vec<_> = all
        .par_iter()
        .map(|seq| {
            let name = seq.iter().map(|u| u.name()).collect::<Vec<_>>().join(",");
            (
                seq,
                run(&firmware, &table, &fixed_point, &fixed_point, seq, name),
            )
        })
        .collect();
    let of_n: Vec<_> = outcomes.iter().filter(|(s, _)| s.len() == n).collect();
    let fell_n = of_n.iter().filter(|(_, o)| !o.stood).count();
    println!("{} sequences of {n} steps, {fell_n} fell", of_n.len());
    for (_, o) in of_n.iter().filter(|(_, o)| !o.stood) {
        println!("  {} fell in step {:?}", o.start, o.fell);
    }
    let fl_minus_5 = ControllerId::new(4)?;
    println!("of {n} steps, ending with fl-5, fell / all, with the controller d steps before it:");
    for u in ControllerSet::Extended.ids() {
        let row: Vec<String> = (1..n)
            .map(|d| {
                let with: Vec<_> = of_n
                    .iter()
                    .filter(|(s, _)| s[n - 1] == fl_minus_5 && s[n - 1 - d] == u)
                    .collect();
                let fell = with.iter().filter(|(_, o)| !o.stood).count();
                format!("d={d}: {fell}/{}", with.len())
            })
            .collect();
        println!("  {:6} {}", u.name(), row.join("  "));
    }
    // The falling sequences with no shorter falling one as their first or
    // their last steps.
    let fell: BTreeSet<Vec<u8>> = outcomes
        .iter()
        .filter(|(_, o)| !o.stood)
        .map(|(s, _)| s.iter().map(|u| u.index() as u8).collect())
        .collect();
    let mut minimal: Vec<&Vec<u8>> = fell
        .iter()
        .filter(|s| (2..s.len()).all(|k| !fell.contains(&s[..k])))
        .filter(|s| (1..s.len() - 1).all(|k| !fell.contains(&s[k..])))
        .collect();
    minimal.sort_by_key(|s| (s.len(), s.iter().map(|&i| name(i)).collect::<Vec<_>>()));
    println!("pub const BASIN_FALLS: &[&[u8]] = &[");
    for s in minimal {
        let indices: Vec<String> = s.iter().map(|i| i.to_string()).collect();
        let names: Vec<&str> = s.iter().map(|&i| name(i)).collect();
        println!("    &[{}], // {}", indices.join(", "), names.join(", "));
    }
    println!("];");
    Ok(())
}

fn name(index: u8) -> &'static str {
    ControllerId::new(index).map_or("?", |c| c.name())
}
