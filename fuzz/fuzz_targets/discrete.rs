//! Fuzz target 4: zero-order hold, Stein, DARE, DLQR and the discrete dual (`harness::discrete`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    advobs_fuzz::harness::discrete(data);
});
