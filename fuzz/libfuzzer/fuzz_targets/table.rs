//! cargo-fuzz target: `canid_fuzz::table`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| canid_fuzz::table(data));
