//! cargo-fuzz target: `canid_fuzz::codec`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| canid_fuzz::codec(data));
