//! `canid-firmware-replay`: the firmware on an emulated Cortex-M4 (QEMU's
//! `netduinoplus2`, an STM32F405 at 168 MHz with the board's 1 MiB of flash
//! and 128 KiB of RAM). It reads `bus.log` from QEMU's working directory
//! over semihosting, replays it through the same
//! [`FirmwareNode`](canid_firmware::FirmwareNode) the host runs (the board's
//! navigator, [`BoardNavigator`](canid_firmware::BoardNavigator), over the
//! committed mesh table in flash), prints every frame the node sends as a
//! `candump -l` line and one `tick`/`plan` line per control tick with the
//! SysTick counts it took, and exits 0 when the frames are the log's, bit
//! for bit (1 otherwise). Run it with
//!
//! ```text
//! qemu-system-arm -cpu cortex-m4 -machine netduinoplus2 -nographic \
//!   -icount shift=0,align=off,sleep=off \
//!   -semihosting-config enable=on,target=native -kernel canid-firmware-replay
//! ```
//!
//! With `-icount shift=0` QEMU's clock advances 1 ns per instruction, so
//! the SysTick counts at 168 MHz are instructions x 0.168.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod counter;
#[cfg(target_os = "none")]
mod lines;
#[cfg(target_os = "none")]
mod run;
#[cfg(target_os = "none")]
mod semihosting;
#[cfg(target_os = "none")]
mod stack;

/// On a host there is nothing to run.
#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!(
        "canid-firmware-replay runs on the emulated Cortex-M4: cargo build -p canid-firmware-emulated --target thumbv7em-none-eabihf --release, then qemu-system-arm (see docs/board.md)"
    );
    std::process::exit(2);
}
