//! `bus-load` and `dbc`: the wire protocol's budget and description.

use super::Outcome;
use canid_host_sim::SimError;
use canid_shared::protocol::CONTROL_PERIOD_US;
use std::path::PathBuf;

/// The `dbc` command's arguments.
#[derive(clap::Args)]
pub struct DbcArgs {
    /// Where to write it (stdout when absent).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Prints the bus budget.
pub fn print_bus_load() {
    use canid_shared::protocol::bus_load;
    use canid_shared::protocol::Transmission;
    canid_host_sim::say!(
        "{:<16} {:>5} {:>4} {:<16} {:>10} {:>9} {:>12} {:>10}",
        "message",
        "id",
        "len",
        "sender",
        "period ms",
        "frame bits",
        "frames/cycle",
        "kbit/s"
    );
    for l in bus_load::message_loads() {
        let period = match l.spec.transmission {
            Transmission::Periodic { period_us, .. } => format!("{}", period_us / 1000),
            Transmission::PeriodicAndEvent {
                period_us,
                max_events_per_s,
                ..
            } => format!("{}+{}/s", period_us / 1000, max_events_per_s),
        };
        canid_host_sim::say!(
            "{:<16} {:>#5x} {:>4} {:<16} {:>10} {:>9} {:>12.3} {:>10.2}",
            l.spec.name,
            l.spec.id,
            l.spec.len,
            l.spec.sender.name(),
            period,
            l.frame_bits,
            l.frames_per_cycle,
            l.bits_per_s / 1000.0
        );
    }
    let u = bus_load::utilisation();
    let cycle_bits = bus_load::BIT_RATE as u64 * CONTROL_PERIOD_US as u64 / 1_000_000;
    canid_host_sim::say!(
        "worst-case utilisation of a {} Mbit/s bus at 1 kHz: {:.1}% (budget {:.0}%){}",
        bus_load::BIT_RATE / 1_000_000,
        100.0 * u,
        100.0 * bus_load::BUDGET,
        if u <= bus_load::BUDGET {
            ""
        } else {
            "  OVER BUDGET"
        }
    );
    canid_host_sim::say!(
        "busiest periodic cycle: {} of {} bits, plus {} bits for a contact event in it",
        bus_load::busiest_cycle_bits(),
        cycle_bits,
        bus_load::contact_event_bits()
    );
}

/// Writes the DBC.
pub fn write_dbc(DbcArgs { out }: DbcArgs) -> Result<Outcome, SimError> {
    let text = canid_shared::protocol::dbc::dbc();
    match out {
        Some(path) => {
            std::fs::write(&path, text).map_err(|source| SimError::Write { path, source })?
        }
        None => canid_host_sim::say!("{}", text.trim_end()),
    }
    Ok(Outcome::Completed)
}
