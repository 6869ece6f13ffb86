//! Fuzz target 3: the sweep engine, the bounds and Proposition 3 (`harness::sweep_bounds`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    advobs_fuzz::harness::sweep_bounds(data);
});
