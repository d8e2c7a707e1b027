//! The firmware's microsecond clock: SysTick interrupts every
//! [`SYSTICK_US`] at the 168 MHz core clock; the time is the interrupts
//! counted plus the counter's progress in the current period.

use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// The core clock, Hz.
pub const CORE_HZ: u32 = 168_000_000;

/// SysTick's period, µs: the fallback timer is checked this often.
pub const SYSTICK_US: u32 = 250;

const RELOAD: u32 = CORE_HZ / 1_000_000 * SYSTICK_US - 1;

/// SysTick periods elapsed (wraps after 12 days; see [`now_us`]).
static PERIODS: AtomicU32 = AtomicU32::new(0);

/// Starts SysTick with its interrupt.
pub fn start(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();
}

/// Called by the SysTick handler.
pub fn period_elapsed() {
    PERIODS.fetch_add(1, Ordering::Relaxed);
}

/// Time since [`start`], µs. Called at SysTick's priority (the handler
/// cannot run in between), so the count and the counter agree.
pub fn now_us() -> u64 {
    let periods = u64::from(PERIODS.load(Ordering::Relaxed));
    let into = u64::from(RELOAD - SYST::get_current().min(RELOAD));
    periods * u64::from(SYSTICK_US) + into / u64::from(CORE_HZ / 1_000_000)
}
