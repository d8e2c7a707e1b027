//! Memory budgets from the linked binaries: the board firmware
//! (`canid-board`, STM32F407VG) and the emulated one
//! (`canid-firmware-replay`) are built for thumbv7em-none-eabihf and their
//! ELF section headers read: flash (code, read-only data with the mesh
//! table, the initial values of `.data`) at most 1 MiB; RAM (`.data`,
//! `.bss`, `.uninit`: the planner pool, the inbox, every static) plus the
//! stack at most 128 KiB. The stack is the reserve below; the emulated
//! replay measures its stack's high-water mark (tests/emulated.rs). Prints
//! the size report (`-- --nocapture`); the figures are in docs/board.md.

// Test helpers outside #[test] functions may panic: that is a test failure.
#![allow(clippy::expect_used, clippy::panic, clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::Command;

const FLASH_BUDGET: u64 = 1024 * 1024;
const RAM_BUDGET: u64 = 128 * 1024;
/// The stack kept free of statics. The emulated replay's measured
/// high-water mark (docs/board.md) includes 6 KiB of its own line and
/// output buffers, which the board does not have.
const STACK_RESERVE: u64 = 8 * 1024;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Builds `package` for the Cortex-M4F; the path of its binary `bin`.
fn build(package: &str, bin: &str) -> PathBuf {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(workspace())
        .args(["build", "-p", package, "--target", "thumbv7em-none-eabihf"])
        .args(["--release", "--locked"])
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "building {package} failed (rustup target add thumbv7em-none-eabihf?):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let target_dir = std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| workspace().join("target"), PathBuf::from);
    target_dir.join("thumbv7em-none-eabihf/release").join(bin)
}

/// An allocated section of a 32-bit little-endian ELF.
struct Section {
    name: String,
    size: u64,
    writable: bool,
    in_file: bool,
}

fn u16_at(b: &[u8], o: usize) -> usize {
    u16::from_le_bytes([b[o], b[o + 1]]) as usize
}

fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

/// The allocated sections (SHF_ALLOC) of an ELF32 file.
fn sections(elf: &[u8]) -> Vec<Section> {
    assert!(
        elf.len() > 52 && &elf[..4] == b"\x7fELF" && elf[4] == 1 && elf[5] == 1,
        "not a 32-bit little-endian ELF"
    );
    let (shoff, shentsize, shnum, shstrndx) = (
        u32_at(elf, 0x20) as usize,
        u16_at(elf, 0x2E),
        u16_at(elf, 0x30),
        u16_at(elf, 0x32),
    );
    let header = |i: usize| &elf[shoff + i * shentsize..shoff + (i + 1) * shentsize];
    let strtab = u32_at(header(shstrndx), 0x10) as usize;
    (0..shnum)
        .map(header)
        .filter(|h| u32_at(h, 0x08) & 0x2 != 0)
        .map(|h| {
            let name_at = strtab + u32_at(h, 0) as usize;
            let end = elf[name_at..].iter().position(|b| *b == 0).unwrap();
            Section {
                name: String::from_utf8_lossy(&elf[name_at..name_at + end]).into_owned(),
                size: u64::from(u32_at(h, 0x14)),
                writable: u32_at(h, 0x08) & 0x1 != 0,
                in_file: u32_at(h, 0x04) != 8, // SHT_NOBITS
            }
        })
        .collect()
}

/// (flash, static RAM) of a binary, with its report printed.
fn report(what: &str, elf: &PathBuf) -> (u64, u64) {
    let bytes = std::fs::read(elf).expect("the ELF");
    let sections = sections(&bytes);
    let flash: u64 = sections.iter().filter(|s| s.in_file).map(|s| s.size).sum();
    let ram: u64 = sections.iter().filter(|s| s.writable).map(|s| s.size).sum();
    println!("{what} ({}):", elf.display());
    for s in &sections {
        println!(
            "  {:<14} {:>8} B {}",
            s.name,
            s.size,
            match (s.in_file, s.writable) {
                (true, false) => "flash",
                (true, true) => "flash + RAM",
                (false, _) => "RAM",
            }
        );
    }
    println!(
        "  flash {flash} B = {:.1} KiB of {} KiB; RAM statics {ram} B = {:.1} KiB, + {} KiB stack reserve = {:.1} KiB of {} KiB",
        flash as f64 / 1024.0,
        FLASH_BUDGET / 1024,
        ram as f64 / 1024.0,
        STACK_RESERVE / 1024,
        (ram + STACK_RESERVE) as f64 / 1024.0,
        RAM_BUDGET / 1024
    );
    (flash, ram)
}

#[test]
fn the_linked_firmware_fits_1_mib_of_flash_and_128_kib_of_ram() {
    let table = std::fs::metadata(workspace().join("mesh-tables/tables/canid8.mesh"))
        .expect("the committed table")
        .len();
    println!(
        "committed mesh table: {table} B = {:.1} KiB (in flash)",
        table as f64 / 1024.0
    );
    for (what, package, bin) in [
        ("board, STM32F407VG", "canid-board", "canid-board"),
        (
            "emulated STM32F405",
            "canid-firmware-emulated",
            "canid-firmware-replay",
        ),
    ] {
        let (flash, ram) = report(what, &build(package, bin));
        assert!(flash >= table, "{what}: the table is not in flash");
        assert!(
            flash <= FLASH_BUDGET,
            "{what}: flash {flash} B over {FLASH_BUDGET} B"
        );
        assert!(
            ram + STACK_RESERVE <= RAM_BUDGET,
            "{what}: RAM {ram} B + {STACK_RESERVE} B of stack over {RAM_BUDGET} B"
        );
    }
}
