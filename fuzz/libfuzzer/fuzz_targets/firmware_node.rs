//! cargo-fuzz target: `canid_fuzz::firmware_node`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    canid_fuzz::firmware_node(data);
});
