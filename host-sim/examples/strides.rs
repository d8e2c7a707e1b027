//! Runs a fixed number of u1 strides (apex to apex, firmware in the loop at
//! 1 kHz) and prints the last apex: the stride benchmark's work as a
//! reporting command, for instruction counts that do not drift with the
//! machine's load:
//!
//! ```text
//! cargo build --release -p canid-host-sim --example strides
//! valgrind --tool=callgrind target/release/examples/strides 20
//! ```

use canid_firmware::FirmwareConfig;
use canid_host_sim::{apex_map, cycles};
use canid_plant::{Model, SimConfig};
use canid_shared::{ControllerId, ModelParams};

fn main() {
    let strides: u32 = match std::env::args().nth(1).map(|a| a.parse()) {
        None => 20,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("usage: strides [COUNT]: {e}");
            std::process::exit(2);
        }
    };
    let start = match cycles::committed_u1() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let model = Model::new(ModelParams::CANID);
    let config = SimConfig::default();
    let firmware = FirmwareConfig::default();
    let mut last = None;
    for _ in 0..strides {
        match apex_map(&model, &config, &firmware, ControllerId::PRIMARY, &start) {
            Ok(s) => last = Some(s),
            Err(e) => {
                eprintln!("stride failed: {e}");
                std::process::exit(1);
            }
        }
    }
    if let Some(s) = last {
        println!(
            "{strides} strides of {:.4} s; last apex {:?}",
            s.period(),
            s.end
        );
    }
}
