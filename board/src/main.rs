//! `canid-board`: the canid firmware on an STM32F407VG (the
//! STM32F4DISCOVERY board, 168 MHz, 1 MiB flash, 128 KiB SRAM) with its
//! bxCAN peripheral (CAN1 on PD0 = RX, PD1 = TX, to a 3.3 V transceiver
//! such as the SN65HVD230), through `stm32f4xx-hal` and `bxcan`, whose
//! `Can` implements `embedded_can::nb::Can`: the same
//! [`FirmwareNode`](canid_firmware::FirmwareNode) as every host run.
//!
//! * The committed mesh table is in flash (`include_bytes!`); all memory is
//!   static (the navigator, its planner the bulk of the RAM, in a
//!   `StaticCell`, initialized in place).
//! * Priorities: the CAN receive interrupt (every frame; the Imu frame
//!   runs the 1 kHz control tick, a contact event an extra one) and SysTick
//!   (every 250 us: the fallback timer's ticks when frames stop) share the
//!   highest priority. Apex planning runs in the EXTI0 interrupt at the
//!   lowest priority, pended by the apex tick: the A* search (millions of
//!   instructions, milliseconds at 168 MHz: docs/board.md has the
//!   measurements) never delays a tick; its plan is adopted in the flight
//!   after its apex (module `planning`).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod app;
#[cfg(target_os = "none")]
mod clock;
#[cfg(target_os = "none")]
mod planning;

/// On a host there is nothing to run.
#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!(
        "canid-board runs on an STM32F407VG: cargo build -p canid-board --target thumbv7em-none-eabihf --release, then probe-rs (see docs/board.md)"
    );
    std::process::exit(2);
}
