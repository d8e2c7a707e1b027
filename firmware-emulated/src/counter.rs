//! The SysTick timer as a free-running counter of core clock cycles (24
//! bits, counting down). Under QEMU with `-icount shift=0` one count is
//! 1/0.168 instructions on the 168 MHz netduinoplus2.

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// The counter's range: intervals must be shorter (about 0.1 s at 168 MHz).
pub const MASK: u32 = 0x00FF_FFFF;

/// Starts SysTick counting the core clock, free running, no interrupt.
pub fn start(syst: &mut SYST) {
    syst.disable_interrupt();
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(MASK);
    syst.clear_current();
    syst.enable_counter();
}

/// The counter now.
pub fn now() -> u32 {
    SYST::get_current()
}

/// Counts from `start` (an earlier [`now`]) to `end`.
pub fn elapsed(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & MASK
}
