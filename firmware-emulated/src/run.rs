//! The replay on the emulated target: `bus.log` in over semihosting, the
//! node's frames and the counts of every control tick out on stdout.

use crate::counter;
use crate::lines::{LineError, Lines};
use crate::semihosting::HostFile;
use crate::stack;
use canid_firmware::replay::{Produced, Replay, ReplayClock};
use canid_firmware::{
    BoardNavigator, BoardPlanner, Firmware, FirmwareConfig, FirmwareNode, NavigatorPolicy, PlanMode,
};
use canid_shared::mesh_table::MeshTable;
use canid_shared::protocol::candump::{parse_line, write_line};
use canid_shared::ControllerId;
use core::fmt::Write as _;
use cortex_m_rt::entry;
use cortex_m_semihosting::debug::{self, EXIT_FAILURE, EXIT_SUCCESS};
use cortex_m_semihosting::hio::{self, HostStream};
use static_cell::StaticCell;

/// The committed mesh table, in flash.
static TABLE: &[u8] = include_bytes!("../../mesh-tables/tables/canid8.mesh");

/// The board's navigator, in static RAM (its planner is most of the RAM).
static NAVIGATOR: StaticCell<BoardNavigator<'static>> = StaticCell::new();

/// The replayed node (it holds the navigator by reference).
static REPLAY: StaticCell<Replay<BoardPlanner<'static, 'static>>> = StaticCell::new();

/// Output collected between semihosting writes.
struct Out {
    stream: Option<HostStream>,
    text: heapless::String<2048>,
}

impl Out {
    fn line(&mut self, args: core::fmt::Arguments<'_>) {
        if self.text.len() > 1536 {
            self.flush();
        }
        let _ = self.text.write_fmt(args);
        let _ = self.text.push('\n');
    }

    fn flush(&mut self) {
        if let Some(s) = self.stream.as_mut() {
            let _ = s.write_all(self.text.as_bytes());
        }
        self.text.clear();
    }
}

macro_rules! out {
    ($out:expr, $($t:tt)*) => { $out.line(format_args!($($t)*)) };
}

#[entry]
fn main() -> ! {
    let ok = run();
    debug::exit(if ok { EXIT_SUCCESS } else { EXIT_FAILURE });
    #[allow(clippy::empty_loop)]
    loop {}
}

/// The whole replay; true when the frames are the log's.
fn run() -> bool {
    let mut out = Out {
        stream: hio::hstdout().ok(),
        text: heapless::String::new(),
    };
    let ok = replay(&mut out);
    out.flush();
    ok
}

fn replay(out: &mut Out) -> bool {
    let Some(mut core) = cortex_m::Peripherals::take() else {
        out!(out, "error: peripherals taken");
        return false;
    };
    counter::start(&mut core.SYST);
    let table = match MeshTable::parse(TABLE) {
        Ok(t) => t,
        Err(e) => {
            out!(out, "error: mesh table: {e}");
            return false;
        }
    };
    let config = FirmwareConfig::default();
    let navigator = NAVIGATOR
        .init_with(|| BoardNavigator::new(table, NavigatorPolicy::default(), PlanMode::Replan));
    let replay = REPLAY.init_with(|| {
        Replay::new(
            FirmwareNode::new(Firmware::with_planner(&config, BoardPlanner(navigator))),
            ReplayClock::Lockstep,
        )
    });
    // As every host run starts it (`canid_firmware_host::started_firmware`).
    replay.node.firmware.start_at_apex(ControllerId::PRIMARY);

    let Some(file) = HostFile::open(c"bus.log") else {
        out!(
            out,
            "error: cannot open bus.log in QEMU's working directory"
        );
        return false;
    };
    let mut lines = Lines::new(file);
    let mut number = 0u32;
    let mut frames = FrameCounts::default();
    let mut produced: heapless::Vec<Produced, 16> = heapless::Vec::new();
    while let Some(line) = lines.next_line() {
        number = number.saturating_add(1);
        let text = match line {
            Ok(t) => t,
            Err(e) => {
                out!(
                    out,
                    "error: bus.log line {number}: {}",
                    match e {
                        LineError::TooLong => "longer than 256 bytes",
                        LineError::NotText => "not text",
                    }
                );
                return false;
            }
        };
        if text.trim().is_empty() {
            continue;
        }
        let parsed = match parse_line(text) {
            Ok(p) => p,
            Err(e) => {
                out!(out, "error: bus.log line {number}: {e}");
                return false;
            }
        };
        // Apex work (searches, goal checks and nearest-node lookups: table
        // scans) runs at low priority on the board, outside the control tick.
        let scans_before = replay.node.firmware.planner().0.stats.table_scans();
        let start = counter::now();
        let ticks = match replay.line(number, &parsed, &mut |p: &Produced| {
            let _ = produced.push(*p);
        }) {
            Ok(ticks) => ticks,
            // The lockstep clock takes no stamps: never refused here.
            Err(e) => {
                out!(out, "error: bus.log line {number}: {e}");
                return false;
            }
        };
        let counts = counter::elapsed(start, counter::now());
        let scans = replay.node.firmware.planner().0.stats.table_scans();
        if scans != scans_before {
            out!(out, "plan {counts} {}", scans - scans_before);
        } else if ticks > 0 {
            out!(out, "tick {counts}");
        } else {
            frames.add(counts);
        }
        for p in produced.iter() {
            let mut frame: heapless::String<64> = heapless::String::new();
            let _ = write_line(&mut frame, p.time_us, "replay", &p.frame);
            out!(out, "{frame}");
        }
        produced.clear();
    }
    let s = replay.finish();
    let nav = replay.node.firmware.planner().0.stats;
    out!(
        out,
        "summary lines={} fed={} ticks={} produced={} logged={} matched={} identical={} digest={:016x}",
        s.lines,
        s.fed,
        s.ticks,
        s.produced,
        s.logged,
        s.matched,
        u8::from(s.identical()),
        s.command_digest
    );
    if let Some(d) = s.first_difference {
        out!(
            out,
            "first_difference index={} log_line={}",
            d.index,
            d.log_line.unwrap_or(0)
        );
    }
    out!(
        out,
        "navigator plans={} no_plans={}",
        nav.plans,
        nav.no_plans
    );
    out!(
        out,
        "frames n={} max={} sum={}",
        frames.n,
        frames.max,
        frames.sum
    );
    let ram = stack::ram_use();
    out!(
        out,
        "ram statics={} stack_used={} stack_room={} flash_table={}",
        ram.statics,
        ram.stack_used,
        ram.stack_room,
        TABLE.len()
    );
    s.identical()
}

/// SysTick counts of the log lines that only fed the inbox.
#[derive(Default)]
struct FrameCounts {
    n: u32,
    max: u32,
    sum: u64,
}

impl FrameCounts {
    fn add(&mut self, counts: u32) {
        self.n += 1;
        self.max = self.max.max(counts);
        self.sum += u64::from(counts);
    }
}

/// A panic (a bug: nothing here panics on any input) is reported and ends
/// the emulation with a failure status.
#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    if let Ok(mut s) = hio::hstderr() {
        let _ = writeln!(s, "panic: {info}");
    }
    debug::exit(EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}
