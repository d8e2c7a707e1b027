//! cargo-fuzz target: `canid_fuzz::replay_log`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    canid_fuzz::replay_log(data);
});
