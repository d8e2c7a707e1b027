//! `canid-firmware-host`: the firmware's CAN node as a host process on a
//! SocketCAN interface, through the same `embedded_can::nb::Can` trait a
//! board's CAN peripheral implements.
//!
//! Lockstep (default): a control tick runs when a sensor cycle's Imu frame
//! (or a contact event frame) arrives, clocked by the cycles served, exactly
//! as the simulator's in-process firmware. Real time: the same triggers on
//! the wall clock, plus the fallback timer that runs ticks (and so the
//! watchdog) when sensor frames stop.
//!
//! The process ends after `--idle-exit` seconds without a received frame
//! and prints its counters as one `canid-firmware-host:` line. Exit status 0, 2
//! for bad arguments, 1 when the interface or the mesh cannot be opened.

use canid_firmware::capacity::PlannerCapacity;
use canid_firmware::schedule::SCHEDULE_CAPACITY;
use canid_firmware::{FirmwareConfig, FirmwareNode, Trigger};
use canid_firmware_host::arguments::{parse_controller, parse_planner_nodes, parse_time_scale};
use canid_firmware_host::{
    configured_firmware, keep_table, navigator_with, plan_mode, read_table_file, workspace_file,
    HostPlanner,
};
use canid_shared::ControllerId;
use clap::{Parser, ValueEnum};
use embedded_can::nb::Can;
use socketcan::Socket;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Timing {
    /// Ticks on sensor cycles, clocked by the cycles served.
    Lockstep,
    /// Ticks on sensor cycles and the fallback timer, on the wall clock.
    Realtime,
}

/// What the exit status says, for `--help`.
const EXIT_STATUS: &str = "\
Exit status:
  0  the bus was idle for --idle-exit seconds (the counters are printed)
  1  the interface or the mesh table could not be opened
  2  bad arguments";

#[derive(Parser)]
#[command(
    name = "canid-firmware-host",
    version,
    about = "canid firmware as a host process on a SocketCAN interface",
    after_help = EXIT_STATUS
)]
struct Cli {
    /// The SocketCAN interface (e.g. vcan0).
    #[arg(long, value_name = "IFACE")]
    can: String,
    /// Timing mode; must match the simulator's `--timing`.
    #[arg(long, value_enum, default_value_t = Timing::Lockstep)]
    timing: Timing,
    /// Controllers for the first steps, comma separated (as `bound --plan`,
    /// at most 65); u1 afterwards. The firmware then does not plan, as
    /// `bound --plan` in-process.
    #[arg(long, value_delimiter = ',', value_parser = parse_controller)]
    plan: Vec<ControllerId>,
    /// The mesh table to plan with when the terrain sensor reports a gap.
    #[arg(
        long,
        default_value_os_t = workspace_file("mesh-tables/tables/canid8.mesh"),
        conflicts_with = "plan"
    )]
    mesh: PathBuf,
    /// Run without a mesh table (no planning, u1 throughout).
    #[arg(long, conflicts_with = "mesh")]
    no_mesh: bool,
    /// Plan once per gap instead of at every apex.
    #[arg(long, conflicts_with = "plan")]
    open_loop: bool,
    /// The planner's search memory, nodes (256 .. 16384, a power of two):
    /// 16384 as on a host, 2048 as the board's.
    #[arg(long, default_value = "16384", value_parser = parse_planner_nodes, conflicts_with = "plan")]
    planner_nodes: PlannerCapacity,
    /// Real time slowed down by this factor (0 < S <= 1), as the
    /// simulator's `--time-scale`: the firmware's clock runs at S times the
    /// wall clock.
    #[arg(long, default_value_t = 1.0, value_parser = parse_time_scale)]
    time_scale: f64,
    /// Exit after this many seconds without a received frame.
    #[arg(long, default_value_t = 5.0, value_parser = parse_seconds)]
    idle_exit: f64,
}

/// The shortest spacing of two periodic frames of a message the
/// real-time firmware takes, µs.
const REALTIME_MIN_SPACING_US: u32 = 50;

fn parse_seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}': not a number"))?;
    if v.is_finite() && v > 0.0 && v <= 86_400.0 {
        Ok(v)
    } else {
        Err(format!("{v}: must be above 0 and at most 86400 s"))
    }
}

fn run(cli: Cli) -> Result<(), String> {
    let navigator = if cli.no_mesh || !cli.plan.is_empty() {
        None
    } else {
        let bytes = read_table_file(&cli.mesh).map_err(|e| {
            format!(
                "{}: {e} (make it with `cargo run --release -p canid-mesh-tables -- mesh`, or pass --no-mesh)",
                cli.mesh.display()
            )
        })?;
        let table = keep_table(bytes).map_err(|e| format!("{}: {e}", cli.mesh.display()))?;
        Some(navigator_with(
            table,
            canid_firmware::NavigatorPolicy::default(),
            plan_mode(cli.open_loop),
            cli.planner_nodes,
        ))
    };
    let firmware = configured_firmware(&FirmwareConfig::default(), &cli.plan, navigator)
        .map_err(|e| format!("--plan: {e}"))?;
    // In real time frames arrive on the wall clock, scattered around the
    // senders' periods by the scheduling of the sending processes (in an
    // emulated guest by tens of ms of wall time): a periodic frame is
    // taken from 50 us after the previous one, which still refuses a frame
    // sent right after a live one (a replay), but not a late cycle followed
    // by one on time.
    let mut node: FirmwareNode<HostPlanner> = match cli.timing {
        Timing::Lockstep => FirmwareNode::new(firmware),
        Timing::Realtime => FirmwareNode::new(firmware).with_min_spacing(REALTIME_MIN_SPACING_US),
    };
    let mut socket = canid_firmware_host::can::open_can(&cli.can)?;
    // Receives wait at most this long, so the timer and the idle exit are
    // checked between frames.
    let poll = match cli.timing {
        Timing::Lockstep => Duration::from_millis(50),
        Timing::Realtime => Duration::from_secs_f64(200e-6 / cli.time_scale),
    };
    socket
        .set_read_timeout(poll)
        .map_err(|e| format!("{}: {e}", cli.can))?;
    eprintln!(
        "canid-firmware-host: on {} ({:?}), {}",
        cli.can,
        cli.timing,
        if !cli.plan.is_empty() {
            "running --plan (no planning)"
        } else if cli.no_mesh {
            "no mesh"
        } else {
            "planning with the mesh"
        }
    );
    let start = Instant::now();
    let scale = cli.time_scale;
    let wall_us = || (start.elapsed().as_secs_f64() * 1e6 * scale) as u64;
    let idle = Duration::from_secs_f64(cli.idle_exit);
    let mut last_frame = Instant::now();
    let mut transport_errors = 0u32;
    loop {
        match socket.receive() {
            Ok(frame) => {
                last_frame = Instant::now();
                let now = match cli.timing {
                    Timing::Lockstep => node.lockstep_time_us(),
                    Timing::Realtime => wall_us(),
                };
                node.handle_frame(&frame, now, &mut socket);
            }
            Err(nb::Error::WouldBlock) => {}
            // Bus error frames and socket errors are counted, not fatal.
            Err(nb::Error::Other(_)) => transport_errors = transport_errors.saturating_add(1),
        }
        if cli.timing == Timing::Realtime && node.cycles() > 0 {
            let now = wall_us();
            if node.timer_due(now) {
                node.control_tick(Trigger::Timer, now, &mut socket);
            }
        }
        if last_frame.elapsed() >= idle {
            break;
        }
    }
    let l = node.link_stats();
    let n = node.stats();
    let f = node.firmware.status();
    println!(
        "canid-firmware-host: cycle_ticks={} event_ticks={} timer_ticks={} safe_ticks={} safe_entries={} accepted={} rejected={} unknown_id={} foreign={} bad_length={} bad_crc={} repeated={} early={} out_of_sequence={} lost={} resyncs={} transmit_failures={} stale_commands={} max_safe_latency_us={} max_safe_after_stale_us={} transport_errors={} saturated_ticks={} bad_terrain={} unpaired_terrain={} apexes={} stale_by_message={}",
        n.cycle_ticks,
        n.event_ticks,
        n.timer_ticks,
        f.safe_ticks,
        f.safe_entries,
        l.accepted,
        l.rejected(),
        l.unknown_id,
        l.foreign_format,
        l.bad_length,
        l.bad_crc,
        l.repeated,
        l.early,
        l.out_of_sequence,
        l.lost,
        l.resyncs,
        n.transmit_failures,
        n.stale_commands,
        n.max_safe_latency_us,
        n.max_safe_after_stale_us,
        transport_errors,
        f.saturated_ticks,
        f.bad_terrain,
        f.unpaired_terrain,
        f.apex_count,
        canid_shared::protocol::MESSAGES
            .iter()
            .zip(n.stale)
            .filter(|(_, count)| *count > 0)
            .map(|(m, count)| format!("{}:{count}", m.name))
            .collect::<Vec<_>>()
            .join(",")
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.plan.len() > SCHEDULE_CAPACITY + 1 {
        use clap::CommandFactory;
        Cli::command()
            .error(
                clap::error::ErrorKind::ValueValidation,
                format!(
                    "--plan: {} controllers, at most {} (the first step and a schedule of {SCHEDULE_CAPACITY})",
                    cli.plan.len(),
                    SCHEDULE_CAPACITY + 1
                ),
            )
            .exit();
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
